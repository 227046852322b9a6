"""Every stage called from Python on the small virtual river gives what the CLI gives.

The chain runs once through the bindings (simulate -> sfm -> water_level -> refraction -> surface -> section ->
ptv / lspiv / stiv -> discharge); each CLI subcommand then runs on the same inputs, and its outputs are compared
with the Python call's: byte for byte where the stage is deterministic, options.json always (the same option
names and defaults: one registration behind both), and the main numbers against the virtual river's truth.
COLMAP itself is not deterministic between two runs (the model's arbitrary scale differs), so sfm is compared
by what it must agree on: the images registered, the check-point errors and the effective options.
"""
import filecmp
import json
import math
import os
import pathlib
import subprocess

import pytest

import rivermetry as rm

ROOT = pathlib.Path(os.environ.get("RIVERMETRY_TEST_TMP", "/tmp/rivermetry_pytest")) / "chain"


def run_cli(cli, *args):
    p = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, "rivermetry %s failed (%d): %s" % (args[0], p.returncode, p.stderr[-2000:])
    return p


def load(path):
    with open(path) as f:
        return json.load(f)


def without_paths(options, roots):
    """options.json with the run's own folders replaced, so that two runs into different folders compare."""
    text = json.dumps(options, sort_keys=True)
    for r in roots:
        text = text.replace(str(r), "<dir>")
    return json.loads(text)


def same_files(py_dir, cli_dir, names):
    for n in names:
        a, b = pathlib.Path(py_dir) / n, pathlib.Path(cli_dir) / n
        assert a.exists() and b.exists(), "missing %s or %s" % (a, b)
        assert filecmp.cmp(a, b, shallow=False), "%s differs between the Python call and the CLI" % n


def same_options(py_dir, cli_dir):
    a = without_paths(load(pathlib.Path(py_dir) / "options.json"), [py_dir])
    b = without_paths(load(pathlib.Path(cli_dir) / "options.json"), [cli_dir])
    assert a == b


@pytest.fixture(scope="module")
def chain(survey):
    """The chain run through the bindings: the StageResult of every stage and the survey folder."""
    import shutil
    shutil.rmtree(ROOT, ignore_errors=True)
    ROOT.mkdir(parents=True)
    S = survey  # rivermetry.simulate(preset="small", seed=1): conftest.py
    O = ROOT / "py"
    r = {"survey": S, "out": O}
    truth = load(S / "truth" / "truth.json")
    r["truth"] = truth
    r["sfm"] = rm.sfm(images=S / "photos", out=O / "sfm", camera=S / "cameras" / "survey_camera.yaml",
                      gcps=S / "gcps.csv", gcp_observations=S / "gcp_observations.csv",
                      waterline_observations=S / "waterline_observations.csv", matcher="sequential",
                      max_features=2500)
    r["water_level"] = rm.water_level(observations=S / "waterline_observations.csv", cameras=O / "sfm" / "cameras.json",
                                      surface_cloud=O / "sfm" / "dense.ply", out=O / "wl")
    level = r["water_level"].report["level"]["water_level_m"]
    r["refraction"] = rm.refraction(cloud=O / "sfm" / "dense.ply", cameras=O / "sfm" / "cameras.json",
                                    out=O / "refr", water_level_m=level)
    r["surface"] = rm.surface(cloud=O / "refr" / "refraction_cloud.ply", out=O / "surf",
                              options={"dem": {"cell_size_m": 0.2}, "dem.max_gap_fill_m": 1.0})
    lines = ROOT / "lines.csv"
    with open(lines, "w") as f:
        f.write("name,x0,y0,x1,y1\n")
        for s in truth["sections"]:
            f.write("%s,%r,%r,%r,%r\n" % (s["id"], s["a"][0], s["a"][1], s["b"][0], s["b"][1]))
    r["lines"] = lines
    r["section"] = rm.section(mesh=O / "surf" / "mesh.ply", lines=lines, water_level_json=O / "wl" / "water_level.json",
                              out=O / "sec")
    video = dict(video=S / "video_fixed.mp4", camera=S / "cameras" / "video_fixed_camera.yaml", gcps=S / "gcps.csv",
                 gcp_pixels=S / "video_fixed_gcp_observations.csv", water_level_json=O / "wl" / "water_level.json",
                 mesh=O / "surf" / "mesh.ply")
    r["video"] = video
    r["ptv"] = rm.ptv(out=O / "ptv", **video)
    r["lspiv"] = rm.lspiv(out=O / "lspiv", **video)
    # truth.json's flow azimuth is counter-clockwise from east (simulation/scene.h), not a bearing.
    r["stiv_lines"] = stiv_lines(O / "ptv" / "velocities.csv", 90.0 - truth["flow_azimuth_deg"], ROOT / "stiv_lines.csv")
    r["stiv"] = rm.stiv(out=O / "stiv", lines_csv=r["stiv_lines"], line_length_m=1.5, **video)
    r["discharge"] = rm.discharge(profile=O / "sec" / "XS4_profile.csv", tracks=O / "ptv" / "velocities.csv",
                                  water_level_json=O / "wl" / "water_level.json", out=O / "q")
    return r


def stiv_lines(velocities_csv, bearing_deg, path):
    """Three 1.5 m search lines along the flow (bearing: clockwise from north) where PTV kept tracks (in the fixed
    camera's view of the water)."""
    import numpy as np
    t = np.genfromtxt(velocities_csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    t = t[t["status"] == "kept"]
    order = np.argsort(t["X"])
    a = math.radians(bearing_deg)
    d = np.array([math.sin(a), math.cos(a)]) * 0.75
    with open(path, "w") as f:
        f.write("x0,y0,x1,y1,id\n")
        for k, q in enumerate((0.3, 0.5, 0.7)):
            i = order[int(q * (len(order) - 1))]
            c = np.array([t["X"][i], t["Y"][i]])
            f.write("%r,%r,%r,%r,%d\n" % (c[0] - d[0], c[1] - d[1], c[0] + d[0], c[1] + d[1], k + 1))
    return path


def test_simulate_same_bytes_as_the_cli(chain, cli):
    cli_dir = ROOT / "survey_cli"
    run_cli(cli, "simulate", "--preset", "small", "--seed", "1", "--out", cli_dir)
    files = sorted(str(p.relative_to(chain["survey"])) for p in chain["survey"].rglob("*") if p.is_file())
    assert "video_fixed.mp4" in files and "truth/truth.json" in files
    same_files(chain["survey"], cli_dir, files)
    assert sorted(str(p.relative_to(cli_dir)) for p in cli_dir.rglob("*") if p.is_file()) == files
    assert len([f for f in files if f.startswith("photos/")]) == 12


def test_sfm_agrees_with_the_cli_and_the_truth(chain, cli):
    S, cli_dir = chain["survey"], ROOT / "cli" / "sfm"
    run_cli(cli, "sfm", "--images", S / "photos", "--out", cli_dir, "--camera", S / "cameras" / "survey_camera.yaml",
            "--gcps", S / "gcps.csv", "--gcp-observations", S / "gcp_observations.csv",
            "--waterline-observations", S / "waterline_observations.csv", "--matcher", "sequential",
            "--max-features", "2500")
    py = chain["sfm"].report
    cl = load(cli_dir / "sfm_report.json")
    assert py["registered_images"] == cl["registered_images"] == 12
    same_options(chain["out"] / "sfm", cli_dir)
    # The check points (independent of the adjustment) within 2 cm in both; the two runs within 1 cm of each other.
    g_py, g_cli = load(chain["out"] / "sfm" / "georef_report.json"), load(cli_dir / "georef_report.json")
    for g in (g_py, g_cli):
        assert g["check_points"] == 2
        assert g["check_rmse_xy_m"] < 0.02 and g["check_rmse_z_m"] < 0.02
    assert abs(g_py["check_rmse_xy_m"] - g_cli["check_rmse_xy_m"]) < 0.01


def test_water_level_same_as_the_cli_and_within_2_cm(chain, cli):
    O, S, cli_dir = chain["out"], chain["survey"], ROOT / "cli" / "wl"
    run_cli(cli, "water-level", "--observations", S / "waterline_observations.csv", "--cameras", O / "sfm" / "cameras.json",
            "--surface-cloud", O / "sfm" / "dense.ply", "--out", cli_dir)
    same_files(O / "wl", cli_dir, ["water_level.json"])
    same_options(O / "wl", cli_dir)
    level = chain["water_level"].report["level"]["water_level_m"]
    assert level == load(cli_dir / "water_level.json")["water_level_m"]
    assert abs(level - chain["truth"]["water_level_m"]) < 0.02


def test_refraction_and_surface_same_as_the_cli(chain, cli):
    O = chain["out"]
    level = chain["water_level"].report["level"]["water_level_m"]
    run_cli(cli, "refraction", "--cloud", O / "sfm" / "dense.ply", "--cameras", O / "sfm" / "cameras.json",
            "--out", ROOT / "cli" / "refr", "--water-level-m", repr(level))
    same_files(O / "refr", ROOT / "cli" / "refr", ["refraction_cloud.ply"])
    same_options(O / "refr", ROOT / "cli" / "refr")
    rep = chain["refraction"].report
    # Refraction makes the bed look shallower by about the refractive index (1.33): corrected / apparent depth.
    assert rep["method"] == "multimedia" and 1.2 < rep["median_depth_ratio"] < 1.45, rep["median_depth_ratio"]
    run_cli(cli, "surface", "--cloud", O / "refr" / "refraction_cloud.ply", "--out", ROOT / "cli" / "surf",
            "--cell", "0.2", "--max-gap", "1.0")
    same_files(O / "surf", ROOT / "cli" / "surf", ["mesh.ply", "dem.tif"])
    same_options(O / "surf", ROOT / "cli" / "surf")
    assert chain["surface"].report["tin"]["faces"] > 1000


def test_section_same_as_the_cli_and_areas_within_10_percent(chain, cli):
    O = chain["out"]
    run_cli(cli, "section", "--mesh", O / "surf" / "mesh.ply", "--lines", chain["lines"], "--water-level-json",
            O / "wl" / "water_level.json", "--out", ROOT / "cli" / "sec")
    same_files(O / "sec", ROOT / "cli" / "sec", ["XS3_profile.csv", "sections.json"])
    true_area = {s["id"]: s["wetted_area_m2"] for s in chain["truth"]["sections"]}
    sections = chain["section"].report["sections"]
    assert len(sections) == len(true_area)
    for s in sections:
        a = s["geometry"]["wetted_area_m2"]
        assert abs(a - true_area[s["name"]]) / true_area[s["name"]] < 0.10, (s["name"], a, true_area[s["name"]])


def video_flags(v):
    return ["--video", v["video"], "--camera", v["camera"], "--gcps", v["gcps"], "--gcp-pixels", v["gcp_pixels"],
            "--water-level-json", v["water_level_json"], "--mesh", v["mesh"]]


@pytest.mark.parametrize("method", ["ptv", "lspiv", "stiv"])
def test_velocimetry_same_as_the_cli(chain, cli, method):
    O, cli_dir = chain["out"], ROOT / "cli" / method
    extra = []
    if method == "stiv":
        extra = ["--lines-csv", chain["stiv_lines"], "--line-length-m", "1.5"]
    run_cli(cli, method, *video_flags(chain["video"]), "--out", cli_dir, *extra)
    same_files(O / method, cli_dir, ["velocities.csv"])
    same_options(O / method, cli_dir)
    rep = chain[method].report
    cli_summary = load(cli_dir / "summary.json")
    assert json.dumps(rep["speed_m_s"] if "speed_m_s" in rep else rep.get("lines"), sort_keys=True) == json.dumps(
        cli_summary["speed_m_s"] if "speed_m_s" in cli_summary else cli_summary.get("lines"), sort_keys=True)


def test_ptv_speeds_against_the_truth(chain):
    # The small preset's surface speeds lie between 0.2 and 1.2 m/s; its PTV median within 7 % of the true field
    # is asserted by the C++ end-to-end test; here: the bindings' velocities are those numbers, read back.
    import numpy as np
    rows = np.genfromtxt(chain["out"] / "ptv" / "velocities.csv", delimiter=",", names=True, dtype=None,
                         encoding="utf-8")
    speed = rows["speed_m_s"][rows["status"] == "kept"]
    assert len(speed) > 50
    assert 0.2 < float(np.median(speed)) < 1.2
    assert abs(float(np.median(speed)) - chain["ptv"].report["speed_m_s"]["median"]) < 1e-3


def test_discharge_same_as_the_cli_and_against_the_truth(chain, cli):
    O = chain["out"]
    run_cli(cli, "discharge", "--profile", O / "sec" / "XS4_profile.csv", "--tracks", O / "ptv" / "velocities.csv",
            "--water-level-json", O / "wl" / "water_level.json", "--out", ROOT / "cli" / "q")
    same_files(O / "q", ROOT / "cli" / "q", ["stations.csv"])
    same_options(O / "q", ROOT / "cli" / "q")
    res = chain["discharge"]
    q = res.report["discharge_m3s"]
    assert q == load(ROOT / "cli" / "q" / "discharge.json")["discharge_m3s"]
    assert res.discharge is not None and math.isclose(res.discharge.discharge_m3s, q)
    # The fixed camera alone sees part of the width (the C++ end-to-end test adds the UAV's tracks); XS4 is the
    # section it sees best (31-45 % of Q measured over 7 runs, Q 3.7-5.1 % low; XS3: ~4 % measured, 12-20 % low).
    q_true = chain["truth"]["discharge_m3s"]
    assert abs(q - q_true) / q_true < 0.10, (q, q_true)
    assert res.report["measured_share_of_discharge"] > 0.2
    lo, hi = res.report["uncertainty"]["interval_95_m3s"]
    assert lo < q < hi


def test_discharge_on_several_sections_gives_each_report(chain, cli):
    O = chain["out"]
    profiles = sorted(str(p) for p in (O / "sec").glob("XS*_profile.csv"))
    res = rm.discharge(profile=profiles, tracks=O / "ptv" / "velocities.csv", water_level_json=O / "wl" / "water_level.json",
                       out=O / "q_all")
    run_cli(cli, "discharge", *sum((["--profile", p] for p in profiles), []), "--tracks", O / "ptv" / "velocities.csv",
            "--water-level-json", O / "wl" / "water_level.json", "--out", ROOT / "cli" / "q_all")
    assert res.discharge is None
    summary = load(ROOT / "cli" / "q_all" / "discharge_summary.json")
    assert math.isclose(res.report["mean_discharge_m3s"], summary["mean_discharge_m3s"], rel_tol=0, abs_tol=0)
    assert len(res.sections) == len(summary["sections"]) >= 2
    assert sorted(s.discharge_m3s for s in res.sections) == sorted(s["discharge_m3s"] for s in summary["sections"])


def test_results_list_their_files(chain):
    r = chain["ptv"]
    assert "velocities.csv" in r.files and "options.json" in r.files
    assert os.path.isfile(r.path("velocities.csv"))
    assert "ptv" in repr(r)


def test_run_project_then_the_cli_finds_every_stage_unchanged(chain, cli):
    """rivermetry.run on a project of the virtual river; `rivermetry run` on the same project afterwards skips every
    stage as unchanged (same inputs, same options: the cache keys agree) and reports the same discharge."""
    S, truth = chain["survey"], chain["truth"]
    sections = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": s["id"]},
         "geometry": {"type": "LineString", "coordinates": [s["a"], s["b"]]}} for s in truth["sections"]]}
    (ROOT / "sections.geojson").write_text(json.dumps(sections))
    # The fixed video only, and the chain's COLMAP model instead of a second COLMAP run (sfm still georeferences
    # it and matches it densely): the run's own stages are what this test is about, not COLMAP's run time.
    videos = "".join("    - name: %s\n      file: %s\n      camera: %s\n      gcp_observations: %s\n" % (
        v["name"], S / v["video"], S / v["camera_file"], S / v["gcp_observations"])
        for v in truth["videos"] if not v.get("jittered"))
    model = sorted((chain["out"] / "sfm" / "colmap" / "sparse").iterdir())[0]
    project = ROOT / "project.yaml"
    text = ("project:\n  name: virtual river from Python\n  crs: %s\n  output_dir: run\n"
            "inputs:\n  photos: {S}/photos\n  camera: {S}/cameras/survey_camera.yaml\n  gcps: {S}/gcps.csv\n"
            "  gcp_observations: {S}/gcp_observations.csv\n  waterline_observations: {S}/waterline_observations.csv\n"
            "  sections: sections.geojson\n  videos:\n%s"
            "sfm:\n  input_model: %s\n"
            "surface:\n  dem:\n    cell_size_m: 0.2\n    max_gap_fill_m: 1.0\n") % (truth["crs"], videos, model)
    project.write_text(text.replace("{S}", str(S)))
    labels = set()
    r = rm.run(project, progress=lambda label, done, total: labels.add(label.split(":")[0]))
    assert r.out_dir == str(ROOT / "run")
    stages = [s["name"] for s in r.report["stages"]]
    assert not any(s["skipped"] for s in r.report["stages"]), stages
    assert {"sfm", "water_level", "refraction", "surface", "sections", "velocimetry", "discharge"} <= set(stages)
    assert "report/report.html" in r.files and os.path.isfile(r.report["report_html"])
    assert {"sfm", "ptv"} <= labels, labels  # dense matching and the video frames reported
    p = run_cli(cli, "run", project)
    assert "(%d skipped as unchanged)" % len(stages) in p.stdout, p.stdout
    cli_summary = load(r.report["summary_json"])
    assert cli_summary["sections"] == r.report["summary"]["sections"]
    assert cli_summary["discharge_m3s"] == r.report["summary"]["discharge_m3s"]
    # The section the fixed camera sees best (see the discharge test above) against the truth.
    xs4 = next(s for s in r.report["summary"]["sections"] if s["id"] == "XS4")
    q_true = truth["discharge_m3s"]
    assert abs(xs4["discharge"]["discharge_m3s"] - q_true) / q_true < 0.10, xs4["discharge"]["discharge_m3s"]


def test_batch_station_from_python_then_the_cli_finds_it_unchanged(chain, cli):
    """rivermetry.batch on a station of the virtual river: its fixed video gives a discharge; the same file listed
    again, a copy dated by its container after the gauge's last reading, and the UAV video at a level above the
    surveyed sections are each recorded failed with the reason (not an error). The CLI afterwards runs nothing and
    lists the same videos."""
    import shutil
    assert shutil.which("ffmpeg"), "the ffmpeg program (scripts/install_deps.sh) is missing"
    S, truth = chain["survey"], chain["truth"]
    (ROOT / "sections.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": s["id"]},
         "geometry": {"type": "LineString", "coordinates": [s["a"], s["b"]]}} for s in truth["sections"]]}))
    fixed = next(v for v in truth["videos"] if not v.get("jittered"))
    uav = next(v for v in truth["videos"] if v.get("jittered"))
    dated = ROOT / "dated.mp4"
    subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-i", str(S / fixed["video"]), "-c", "copy", "-metadata",
                    "creation_time=2026-06-01T12:00:00Z", str(dated)], check=True)
    (ROOT / "gauge.csv").write_text("time,level_m,u_level_m\n2026-06-01T09:00:00Z,%.3f,0.004\n"
                                    "2026-06-01T11:00:00Z,%.3f,0.004\n" % (truth["water_level_m"], truth["water_level_m"]))
    model = sorted((chain["out"] / "sfm" / "colmap" / "sparse").iterdir())[0]
    def entry(v, level="    level_m: %.3f\n    level_std_m: 0.005\n" % truth["water_level_m"]):
        return "    camera: {S}/%s\n    gcp_observations: {S}/%s\n%s" % (v["camera_file"], v["gcp_observations"], level)
    text = ("name: python station\ncrs: %s\noutput_dir: station_out\nsection: XS4\nlevels: {gauge: gauge.csv}\n"
            "survey:\n  inputs: {photos: {S}/photos, camera: {S}/cameras/survey_camera.yaml, gcps: {S}/gcps.csv, "
            "gcp_observations: {S}/gcp_observations.csv, waterline_observations: {S}/waterline_observations.csv, "
            "sections: sections.geojson}\n  sfm: {input_model: %s}\n"
            "  surface: {dem: {cell_size_m: 0.2, max_gap_fill_m: 1.0}}\n"
            "videos:\n  - file: {S}/%s\n    time: 2026-06-01T10:00:00Z\n%s"
            "  - file: {S}/%s\n    name: again\n    time: 2026-06-01T10:15:00Z\n%s"
            "  - file: %s\n    time: {from: container}\n%s"
            "  - file: {S}/%s\n    time: 2026-06-01T10:30:00Z\n    moving: true\n%s") % (
        truth["crs"], model, fixed["video"], entry(fixed), fixed["video"], entry(fixed), dated, entry(fixed, ""),
        uav["video"], entry(uav, "    level_m: 105.0\n"))
    station = ROOT / "station.yaml"
    station.write_text(text.replace("{S}", str(S)))
    r = rm.batch(station)
    videos = {v["name"]: v for v in r.report["videos"]}
    assert r.report["ok"] == 1 and r.report["failed"] == 3, r.report
    assert "the same file as video" in videos["again"]["reason"], videos["again"]
    assert videos["dated"]["time"] == "2026-06-01T12:00:00Z", videos["dated"]
    assert "after the gauge series" in videos["dated"]["reason"], videos["dated"]
    assert "would need extrapolating" in videos[pathlib.Path(uav["video"]).stem]["reason"]
    ok = videos[pathlib.Path(fixed["video"]).stem]
    assert ok["status"] == "ok" and ok["section"] == "XS4", ok
    assert abs(ok["discharge_m3s"] / truth["discharge_m3s"] - 1) < 0.10, ok["discharge_m3s"]
    assert "timeseries.csv" in r.files and "report/station.html" in r.files
    p = run_cli(cli, "batch", station)
    assert "(0 run now)" in p.stdout, p.stdout
    assert run_cli(cli, "batch", station, "--list-videos").stdout.split() == \
        rm.batch(station, list_videos=True).report["videos"]
