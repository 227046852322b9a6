#!/usr/bin/python3
"""A stand-in for `rivermetry batch` (issue 17) to test the workflow engines without building rivermetry.

It implements exactly the command line the C++ batch runner will have:

  fake_rivermetry.py batch STATION.yaml                      the local engine (survey, every video, collect)
  fake_rivermetry.py batch STATION.yaml --step survey        -> <out>/survey/done.json
  fake_rivermetry.py batch STATION.yaml --step video --video NAME
                                                             -> <out>/videos/NAME/done.json (written last, atomically)
  fake_rivermetry.py batch STATION.yaml --step collect       -> <out>/timeseries.csv, <out>/report/station.html
  fake_rivermetry.py batch STATION.yaml --list-videos        one video name per line, exit 0
  fake_rivermetry.py batch STATION.yaml --engine snakemake [--cores N] [--cluster slurm]
                                                             runs scripts/station.smk (the command line the C++
                                                             side should build; printed on stderr)

station.yaml (the subset the fake reads):
  output_dir: out            # relative to the station file's folder
  videos: [videos/*.mp4]     # globs relative to the station file's folder; NAME is the file's stem

Every step is idempotent: a step whose done.json exists is skipped. The results are deterministic (no
clocks, no host names in them), so two engines' outputs can be compared byte for byte.

Exit codes (the ones recommended for the C++ side):
  0  the step finished; for a video also when the video itself failed: then done.json has
     "status": "failed" and a "reason", so that collect still runs and reports it
  1  the step could not run at all (a crash, an I/O error): no done.json is written, the engine marks the
     job failed and collect does not run until it is retried
  2  usage or configuration error (bad station file, unknown video, survey missing)

Knobs for the tests (environment):
  FAKE_RM_SLEEP=S        seconds each video takes (default 1.0; survey and collect take a fifth of it)
  FAKE_RM_FAIL=a,b       videos whose processing fails (done.json status "failed", exit 0)
  FAKE_RM_CRASH=a,b      videos whose step crashes (exit 1, no done.json)
  FAKE_RM_LINGER=S       seconds a video step lingers after writing done.json (a kill in that window leaves
                         a finished marker that Snakemake's metadata still calls incomplete)
  FAKE_RM_LOG=FILE       append "start|end <step> <name> <unix time> <pid> <host>" lines (to check parallelism,
                         what ran, and the per-job overhead); the lines never go into the results
"""
import glob
import hashlib
import json
import os
import socket
import subprocess
import sys
import time

STEPS = ("survey", "video", "collect")


def die(code, msg):
    print(f"rivermetry batch: {msg}", file=sys.stderr)
    sys.exit(code)


def load_station(path):
    try:
        import yaml
        with open(path) as f:
            st = yaml.safe_load(f) or {}
    except (OSError, ValueError) as e:
        die(2, f"cannot read station file {path}: {e}")
    if not isinstance(st, dict) or "videos" not in st:
        die(2, f"{path}: needs 'videos' (a list of globs)")
    base = os.path.dirname(os.path.abspath(path))
    out = os.path.join(base, st.get("output_dir", "out"))
    globs = st["videos"] if isinstance(st["videos"], list) else [st["videos"]]
    names = {}
    for g in globs:
        for f in sorted(glob.glob(os.path.join(base, g))):
            name = os.path.splitext(os.path.basename(f))[0]
            if name in names and names[name] != f:
                die(2, f"two videos have the name {name}: {names[name]} and {f}")
            names[name] = f
    return out, dict(sorted(names.items()))


def log(event, step, name=""):
    if event == "start":  # into the step's own log (stderr): where it ran
        print(f"rivermetry batch: {step} {name} on {socket.gethostname()} pid {os.getpid()} "
              f"SLURM_JOB_ID={os.environ.get('SLURM_JOB_ID', '-')}", file=sys.stderr)
    path = os.environ.get("FAKE_RM_LOG")
    if path:
        with open(path, "a") as f:
            f.write(f"{event} {step} {name or '-'} {time.time():.3f} {os.getpid()} {socket.gethostname()}\n")


def write_atomic(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def dumps(obj):
    return json.dumps(obj, indent=2, sort_keys=True) + "\n"


def env_list(var):
    return {s for s in os.environ.get(var, "").split(",") if s}


def sleep_s():
    return float(os.environ.get("FAKE_RM_SLEEP", "1.0"))


def step_survey(out, videos):
    marker = os.path.join(out, "survey", "done.json")
    if os.path.exists(marker):
        return 0
    log("start", "survey")
    time.sleep(sleep_s() / 5)
    write_atomic(os.path.join(out, "survey", "sections.csv"), "section,station_m,bed_z_m\nS1,0.0,-1.20\nS1,5.0,-1.85\n")
    write_atomic(marker, dumps({"status": "ok", "step": "survey", "water_level_m": 101.25}))
    log("end", "survey")
    return 0


def step_video(out, videos, name):
    if name not in videos:
        die(2, f"no video named {name} (see --list-videos)")
    if not os.path.exists(os.path.join(out, "survey", "done.json")):
        die(2, "the survey has not run (run --step survey first)")
    d = os.path.join(out, "videos", name)
    marker = os.path.join(d, "done.json")
    if os.path.exists(marker):
        return 0
    log("start", "video", name)
    time.sleep(sleep_s())
    if name in env_list("FAKE_RM_CRASH"):
        log("end", "video", name)
        die(1, f"video {name}: simulated crash")
    h = int(hashlib.sha256(name.encode()).hexdigest()[:8], 16)
    if name in env_list("FAKE_RM_FAIL"):
        result = {"status": "failed", "step": "video", "video": name,
                  "reason": "velocimetry: no particle tracks found (simulated failure)"}
    else:
        q = 10.0 + (h % 1000) / 100.0
        stage = 101.0 + (h % 50) / 100.0
        write_atomic(os.path.join(d, "velocity.csv"), f"station_m,v_ms\n0.0,0.{h % 7 + 2}\n5.0,0.{h % 5 + 3}\n")
        result = {"status": "ok", "step": "video", "video": name, "discharge_m3s": round(q, 3),
                  "stage_m": round(stage, 3), "time": f"2026-06-{1 + h % 28:02d}T12:00:00Z"}
    write_atomic(marker, dumps(result))
    log("end", "video", name)
    time.sleep(float(os.environ.get("FAKE_RM_LINGER", "0")))
    return 0


def step_collect(out, videos):
    log("start", "collect")
    time.sleep(sleep_s() / 5)
    rows, failed, missing = [], [], []
    for name in videos:
        p = os.path.join(out, "videos", name, "done.json")
        if not os.path.exists(p):
            missing.append(name)
            continue
        with open(p) as f:
            r = json.load(f)
        if r.get("status") == "ok":
            rows.append(r)
        else:
            failed.append((name, r.get("reason", "")))
    rows.sort(key=lambda r: (r["time"], r["video"]))
    csv = "time,video,stage_m,discharge_m3s\n" + "".join(
        f"{r['time']},{r['video']},{r['stage_m']:.3f},{r['discharge_m3s']:.3f}\n" for r in rows)
    write_atomic(os.path.join(out, "timeseries.csv"), csv)
    html = ["<!doctype html><html><head><meta charset='utf-8'><title>station</title></head><body>",
            f"<h1>Station report</h1><p>{len(rows)} videos measured, {len(failed)} failed, {len(missing)} missing.</p>",
            "<ul>"] + [f"<li>failed: {n}: {why}</li>" for n, why in failed] + \
           [f"<li>missing: {n}</li>" for n in missing] + ["</ul></body></html>\n"]
    write_atomic(os.path.join(out, "report", "station.html"), "\n".join(html))
    log("end", "collect")
    return 0


def engine_snakemake(station, out, cores, cluster):
    """The command line the C++ `--engine snakemake` should run (docs/batch_engines.md).

    One `rivermetry batch` per output folder at a time (an flock the kernel drops when the process dies), so a
    Snakemake lock left behind by a killed run is stale for sure and `--unlock` is safe before every run.
    """
    import fcntl
    here = os.path.dirname(os.path.abspath(__file__))
    snakefile = os.environ.get("RIVERMETRY_SNAKEFILE", os.path.join(here, "..", "..", "scripts", "station.smk"))
    snakefile = os.path.abspath(snakefile)
    os.makedirs(out, exist_ok=True)
    lock = open(os.path.join(out, ".batch.lock"), "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        die(2, f"another `rivermetry batch` works on {out}")
    base = ["snakemake", "--snakefile", snakefile, "--directory", out,
            "--config", f"station={os.path.abspath(station)}", f"rivermetry={os.path.abspath(sys.argv[0])}",
            f"output_dir={out}"]
    run = ["--keep-going", "--rerun-incomplete", "--rerun-triggers", "input", "--printshellcmds"]
    if cluster == "slurm":
        run += ["--profile", os.path.join(os.path.dirname(snakefile), "snakemake", "slurm")]
        if cores:
            run += ["--jobs", str(cores)]
    elif cluster:
        die(2, f"--cluster {cluster}: only slurm")
    else:
        run += ["--cores", str(cores or "all")]
    subprocess.run(base + ["--unlock"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    print("+ " + " ".join(base + run), file=sys.stderr)
    return subprocess.call(base + run)


def main(argv):
    if len(argv) < 2 or argv[0] != "batch":
        die(2, "usage: batch STATION.yaml [--step survey|video|collect] [--video NAME] [--list-videos] "
               "[--engine local|snakemake] [--cores N] [--cluster slurm]")
    station = argv[1]
    opts, i = {}, 2
    while i < len(argv):
        a = argv[i]
        if a == "--list-videos":
            opts["list"] = True
            i += 1
        elif a in ("--step", "--video", "--engine", "--cores", "--cluster") and i + 1 < len(argv):
            opts[a[2:]] = argv[i + 1]
            i += 2
        else:
            die(2, f"unknown or incomplete option {a}")
    out, videos = load_station(station)
    if opts.get("list"):
        sys.stdout.write("".join(n + "\n" for n in videos))
        return 0
    if opts.get("engine", "local") == "snakemake":
        return engine_snakemake(station, out, opts.get("cores"), opts.get("cluster"))
    step = opts.get("step")
    if step is None:
        rc = step_survey(out, videos)
        for n in videos:
            rc = max(rc, step_video(out, videos, n))
        return max(rc, step_collect(out, videos))
    if step not in STEPS:
        die(2, f"--step must be one of {', '.join(STEPS)}")
    if step == "video":
        if "video" not in opts:
            die(2, "--step video needs --video NAME")
        return step_video(out, videos, opts["video"])
    return step_survey(out, videos) if step == "survey" else step_collect(out, videos)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
