"""rivermetry.rating against an independent reference: scipy.optimize.curve_fit on the same 1-control gaugings
(weighted by u(Q): sigma=u, absolute_sigma=True). With flat priors (a section control: no exponent prior, no
profile) and no remnant error the posterior mode is the weighted least-squares fit, so the parameters agree to
well within their standard uncertainty; the posterior standard deviations agree with curve_fit's (linearised)
ones to within the non-linearity of the model."""
import csv
import json

import numpy as np
import pytest

import rivermetry as rm

scipy_optimize = pytest.importorskip("scipy.optimize")


def power_law(h, h0, a, b):
    return a * np.clip(h - h0, 1e-12, None) ** b


def gaugings(seed, n=10, rel_u=0.03, truth=(100.0, 12.0, 1.67)):
    rng = np.random.default_rng(seed)
    h = np.sort(rng.uniform(100.15, 101.5, n))
    q_true = power_law(h, *truth)
    u = rel_u * q_true
    return h, q_true + u * rng.standard_normal(n), u


def write_csv(path, h, q, u):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["h_m", "Q_m3s", "u_Q_m3s"])
        for row in zip(h, q, u):
            w.writerow(["%.6f" % row[0], "%.8f" % row[1], "%.8f" % row[2]])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_rating_mode_is_the_weighted_least_squares_fit_of_scipy(tmp, seed):
    h, q, u = gaugings(seed)
    # The CSV rounds the values: the reference fits the same rounded numbers.
    write_csv(tmp / "g.csv", h, q, u)
    data = np.loadtxt(tmp / "g.csv", delimiter=",", skiprows=1)
    h, q, u = data[:, 0], data[:, 1], data[:, 2]
    p0 = (h.min() - 0.1, 10.0, 1.6)
    popt, pcov = scipy_optimize.curve_fit(power_law, h, q, p0=p0, sigma=u, absolute_sigma=True,
                                          bounds=([-np.inf, 1e-9, 0.5], [h.min() - 1e-9, np.inf, 5.0]),
                                          max_nfev=100000, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    std = np.sqrt(np.diag(pcov))

    r = rm.rating(gaugings=tmp / "g.csv", out=tmp / "out", controls="1", control_types="section", remnant="none",
                  samples=20000, burn_in=10000, keep_outliers=True)
    params = {p["name"]: p for p in r.report["parameters"]}
    names = ["h0_1", "a_1", "b_1"]
    for j, name in enumerate(names):
        mine = params[name]["map"]
        # the mode: within 0.01 % of scipy's value (of its distance from the lowest stage for h0) and within
        # 0.001 std (measured: ~5e-7 std)
        scale = abs(popt[j]) if name != "h0_1" else h.min() - popt[j]
        assert abs(mine - popt[j]) <= 1e-4 * scale, (name, mine, popt[j])
        assert abs(mine - popt[j]) <= 1e-3 * std[j], (name, mine, popt[j], std[j])
        # the posterior standard deviation vs the linearised one (measured: 0.98-1.04)
        ratio = params[name]["std"] / std[j]
        assert 0.85 < ratio < 1.2, (name, params[name]["std"], std[j])
    # chi2 of the fit equals scipy's weighted sum of squares at its optimum
    chi2 = float(np.sum(((q - power_law(h, *popt)) / u) ** 2))
    assert r.report["gaugings"]["chi2"] == pytest.approx(chi2, rel=1e-4, abs=1e-6)
    # the files the subcommand writes
    for f in ("rating.json", "rating_curve.csv", "gaugings_residuals.csv", "rating.svg", "options.json"):
        assert f in r.files
    saved = json.loads((tmp / "out" / "rating.json").read_text())
    assert saved["controls"] == 1


def test_rating_cli_and_python_write_the_same_curve(tmp, cli):
    import subprocess
    h, q, u = gaugings(7)
    write_csv(tmp / "g.csv", h, q, u)
    rm.rating(gaugings=tmp / "g.csv", out=tmp / "py", samples=2000, burn_in=1000)
    p = subprocess.run([cli, "rating", "--gaugings", str(tmp / "g.csv"), "--out", str(tmp / "cli"), "--samples",
                        "2000", "--burn-in", "1000"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (tmp / "py" / "rating_curve.csv").read_text() == (tmp / "cli" / "rating_curve.csv").read_text()


def test_rating_bad_gaugings_raise_an_input_error_naming_the_line(tmp):
    (tmp / "g.csv").write_text("h_m,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n100.5,x,0.05\n100.9,4.1,0.1\n")
    with pytest.raises(rm.InputError, match=r"g\.csv:3: column 'Q_m3s': 'x'"):
        rm.rating(gaugings=tmp / "g.csv", out=tmp / "out")
