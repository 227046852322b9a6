"""`rivermetry batch` on the virtual river's station preset (`rivermetry simulate --preset station`: one survey, 10
fixed-camera videos at 5 stages of a flood wave, a noisy gauge, the true rating curve): each video's discharge and
the fitted rating curve against the truth, adding videos runs only those, a killed batch resumes to the same
results, and the Snakemake engine gives the same results as the built-in one.

Run by CTest (station.batch) with RIVERMETRY_BIN set; RIVERMETRY_STATION_DIR holds the simulated station (made once
per build tree, ~1.5 min)."""
import csv
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pytest

BIN = os.environ.get("RIVERMETRY_BIN", "rivermetry")
WORK = pathlib.Path(os.environ.get("RIVERMETRY_STATION_DIR", "/tmp/rivermetry-station-test"))
SIM = WORK / "sim"


def run(*args, check=True, **kw):
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, **kw)
    if check and p.returncode != 0:
        raise AssertionError("%s failed (%d):\n%s\n%s" % (args, p.returncode, p.stdout, p.stderr[-4000:]))
    return p


def rows(path):
    with open(path, newline="") as f:
        return {r["video"]: r for r in csv.DictReader(f)}


def station_file(name, output_dir, glob="videos/station_*.mp4"):
    """A copy of the simulated station.yaml with another output folder and video glob (paths stay relative to SIM)."""
    text = (SIM / "station.yaml").read_text()
    assert "output_dir: station_out" in text and "glob: videos/station_*.mp4" in text, text
    text = text.replace("output_dir: station_out", "output_dir: " + str(output_dir))
    text = text.replace("glob: videos/station_*.mp4", "glob: " + glob)
    path = SIM / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def station():
    if not (SIM / "truth" / "station.json").exists():
        shutil.rmtree(SIM, ignore_errors=True)
        run("simulate", "--preset", "station", "--out", SIM)
    truth = json.loads((SIM / "truth" / "station.json").read_text())
    return truth


@pytest.fixture(scope="module")
def first_run(station):
    """The batch with two videos held back (they are added in test_adding_videos_runs_only_those)."""
    out = WORK / "out_a"
    shutil.rmtree(out, ignore_errors=True)
    held = WORK / "held"
    shutil.rmtree(held, ignore_errors=True)
    held.mkdir(parents=True)
    videos = sorted((SIM / "videos").glob("station_*.mp4"))
    assert len(videos) >= 10, videos
    for v in videos[-2:]:
        shutil.move(str(v), held / v.name)
    try:
        f = station_file("station_a.yaml", out)
        t0 = time.time()
        p = run("batch", f)
        first_seconds = time.time() - t0
    finally:
        for v in held.iterdir():
            shutil.move(str(v), SIM / "videos" / v.name)
    return {"out": out, "file": f, "stdout": p.stdout, "seconds": first_seconds, "videos": len(videos) - 2}


def true_by_video(station):
    out = {}
    for v in station["videos"]:
        name = pathlib.Path(v["file"]).stem
        out[name] = v
    return out


def test_each_video_within_5_percent_of_the_true_discharge(station, first_run):
    ts = rows(first_run["out"] / "timeseries.csv")
    truth = true_by_video(station)
    assert len(ts) == first_run["videos"]
    errors = []
    for name, r in ts.items():
        assert r["status"] == "ok", (name, r["reason"])
        t = truth[name]
        q, qt = float(r["Q_m3s"]), t["discharge_m3s"]
        errors.append((name, 100 * (q / qt - 1)))
        assert abs(q / qt - 1) <= 0.05, (name, q, qt)
        assert abs(float(r["level_m"]) - t["level_m"]) < 0.015, (name, r["level_m"], t["level_m"])
        assert float(r["Q_p025_m3s"]) <= qt <= float(r["Q_p975_m3s"]), (name, r, qt)
    print("Q errors (%):", ", ".join("%s %+.1f" % e for e in errors))


def test_the_rating_curve_within_3_percent_of_the_truth_and_inside_its_band(station, first_run):
    out = first_run["out"]
    rating = json.loads((out / "rating" / "rating.json").read_text())
    with open(SIM / "truth" / "rating_curve.csv", newline="") as f:
        true_curve = [(float(r["h_m"]), float(r["Q_m3s"])) for r in csv.DictReader(f)]
    with open(out / "rating" / "rating_curve.csv", newline="") as f:
        fitted = [r for r in csv.DictReader(f)]
    hs = [float(r["h_m"]) for r in fitted]
    lo, hi = rating["gauged_range_m"] if "gauged_range_m" in rating else (min(hs), max(hs))
    worst = 0.0
    checked = 0
    for h, qt in true_curve:
        if not lo <= h <= hi:
            continue
        # the fitted curve at h by linear interpolation of its table
        k = next(i for i in range(1, len(hs)) if hs[i] >= h)
        w = (h - hs[k - 1]) / (hs[k] - hs[k - 1])
        at = lambda c: (1 - w) * float(fitted[k - 1][c]) + w * float(fitted[k][c])
        q = at("Q_m3s")
        worst = max(worst, abs(q / qt - 1))
        assert at("total_p025_m3s") <= qt <= at("total_p975_m3s"), (h, qt, at("total_p025_m3s"), at("total_p975_m3s"))
        checked += 1
    assert checked >= 20, checked
    assert worst <= 0.03, worst
    print("rating: worst %.2f %% over %d true-curve points in [%.3f, %.3f] m" % (100 * worst, checked, lo, hi))


def test_the_station_report_shows_hydrograph_curve_and_gaugings(first_run):
    html = (first_run["out"] / "report" / "station.html").read_text()
    for text in ("Discharge at the station", "Rating curve", "Gaugings", "Water level at the station", "<svg"):
        assert text in html, text
    links = [l for l in html.split('href="')[1:] if l.startswith("../videos/")]
    assert len(links) == first_run["videos"], len(links)
    for l in links:
        assert (first_run["out"] / "report" / l.split('"')[0]).resolve().exists(), l


def test_adding_videos_runs_only_those(first_run):
    p = run("batch", first_run["file"])
    assert "(2 run now)" in p.stdout, p.stdout
    assert "10 videos" in p.stdout or "12 videos" in p.stdout, p.stdout
    ts = rows(first_run["out"] / "timeseries.csv")
    assert len(ts) == first_run["videos"] + 2
    assert all(r["status"] == "ok" for r in ts.values()), [r["reason"] for r in ts.values() if r["status"] != "ok"]
    # and a third run runs nothing
    assert "(0 run now)" in run("batch", first_run["file"]).stdout


def subset_glob():
    return "videos/station_20260602*.mp4"  # the four videos of the second day


def copy_survey(src, dst):
    shutil.rmtree(dst, ignore_errors=True)
    dst.mkdir(parents=True)
    shutil.copytree(src / "survey", dst / "survey", symlinks=True)


def test_a_killed_batch_resumes_to_the_same_results(first_run):
    ref = rows(first_run["out"] / "timeseries.csv")
    out = WORK / "out_killed"
    copy_survey(first_run["out"], out)
    f = station_file("station_killed.yaml", out, subset_glob())
    proc = subprocess.Popen([BIN, "batch", str(f)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and len(list(out.glob("videos/*/done.json"))) < 2 and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, "the batch ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(list(out.glob("videos/*/done.json")))
    assert 2 <= done < 4, done
    assert not (out / "timeseries.csv").exists()
    p = run("batch", f)
    assert "(%d run now)" % (4 - done) in p.stdout, p.stdout
    got = rows(out / "timeseries.csv")
    assert len(got) == 4
    for name, r in got.items():
        for col in ("status", "level_m", "Q_m3s", "u_Q_m3s", "Q_p025_m3s", "Q_p975_m3s", "vectors_used"):
            assert r[col] == ref[name][col], (name, col, r[col], ref[name][col])


def test_the_snakemake_engine_gives_the_same_results(first_run):
    assert shutil.which("snakemake"), "snakemake (scripts/install_deps.sh) is missing"
    ref = rows(first_run["out"] / "timeseries.csv")
    out = WORK / "out_snakemake"
    copy_survey(first_run["out"], out)
    f = station_file("station_snakemake.yaml", out, subset_glob())
    t0 = time.time()
    p = run("batch", f, "--engine", "snakemake", "--cores", "2")
    seconds = time.time() - t0
    got = rows(out / "timeseries.csv")
    assert len(got) == 4, p.stdout
    for name, r in got.items():
        for col in ("status", "level_m", "Q_m3s", "u_Q_m3s", "Q_p025_m3s", "Q_p975_m3s", "vectors_used"):
            assert r[col] == ref[name][col], (name, col, r[col], ref[name][col])
    log = (out / "snakemake" / "snakemake.log").read_text()
    assert "rule video" in log and "(100%) done" in log, log[-2000:]
    print("snakemake engine: 4 videos in %.1f s (first local batch: %d videos in %.1f s)"
          % (seconds, first_run["videos"], first_run["seconds"]))


@pytest.mark.skipif(os.environ.get("RIVERMETRY_SLURM_TESTS") != "1",
                    reason="set RIVERMETRY_SLURM_TESTS=1 (starts a single-node Slurm: scripts/slurm_local.sh, as root)")
def test_the_snakemake_engine_on_a_single_node_slurm_gives_the_same_results(first_run):
    root = pathlib.Path(__file__).resolve().parents[2]
    script = root / "scripts" / "slurm_local.sh"
    started = subprocess.run(["bash", str(script), "status"], capture_output=True).returncode != 0
    if started:
        subprocess.run(["bash", str(script), "start"], check=True)
    try:
        env = dict(os.environ)
        env.update(line.split("=", 1) for line in
                   subprocess.run(["bash", str(script), "env"], capture_output=True, text=True, check=True)
                   .stdout.replace("export ", "").split())
        ref = rows(first_run["out"] / "timeseries.csv")
        out = WORK / "out_slurm"
        copy_survey(first_run["out"], out)
        f = station_file("station_slurm.yaml", out, subset_glob())
        t0 = time.time()
        run("batch", f, "--engine", "snakemake", "--profile", root / "scripts" / "snakemake" / "slurm", "--jobs", "2",
            env=env)
        seconds = time.time() - t0
        got = rows(out / "timeseries.csv")
        assert len(got) == 4
        for name, r in got.items():
            for col in ("status", "level_m", "Q_m3s", "u_Q_m3s", "Q_p025_m3s", "Q_p975_m3s", "vectors_used"):
                assert r[col] == ref[name][col], (name, col)
        assert len(list((out / "logs" / "slurm").glob("video-*.out"))) == 4
        print("single-node Slurm: 4 videos + collect as Slurm jobs in %.1f s" % seconds)
    finally:
        if started:
            subprocess.run(["bash", str(script), "stop"])
