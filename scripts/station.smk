# Snakemake (7.21) workflow for `rivermetry batch station.yaml` (issue 17, docs/batch_engines.md).
#
#   survey  -> <out>/survey/done.json                once per station
#   video   -> <out>/videos/{name}/done.json         one job per video; needs the survey
#   collect -> <out>/timeseries.csv, <out>/report/station.html   after every video
#
# Config (--config key=value):
#   station     path to station.yaml (required)
#   rivermetry  path to the rivermetry binary (default: `rivermetry` on PATH)
#   output_dir  the station's output folder (required; the workflow's working directory, so
#               .snakemake/ metadata, locks and logs/ live there, one per station)
#   {survey,video,collect}_threads, _mem_mb, _runtime   per-rule resources (defaults below; runtime in minutes)
#   step_args   extra flags of every step (e.g. --force, which `rivermetry batch --engine snakemake --force` passes
#               with --forceall)
#
# The video names come from `rivermetry batch <station> --list-videos`, run when the Snakefile is parsed
# (also inside every cluster job, which parses it again: the command has to be quick and deterministic).
#
# A video whose own processing fails still finishes its step (exit 0, done.json with "status": "failed"),
# so collect runs and reports it; a step that crashes (exit != 0) fails its job, --keep-going lets the other
# videos go on, and collect waits for a rerun.
#
# Run it (the flags that matter are explained in docs/batch_engines.md):
#   snakemake -s scripts/station.smk -d OUT --config station=S.yaml rivermetry=BIN output_dir=OUT \
#             --cores 2 --keep-going --rerun-incomplete --rerun-triggers input

import os
import shlex
import subprocess

for _key in ("station", "output_dir"):
    if not config.get(_key):
        raise WorkflowError(f"station.smk needs --config {_key}=...")

STATION = os.path.abspath(config["station"])
OUT = os.path.abspath(config["output_dir"])
_rm = str(config.get("rivermetry", "rivermetry"))
RIVERMETRY = os.path.abspath(_rm) if os.sep in _rm else _rm
RM = f"{shlex.quote(RIVERMETRY)} batch {shlex.quote(STATION)}"
if config.get("step_args"):
    RM += " " + " ".join(shlex.quote(a) for a in str(config["step_args"]).split())


def _list_videos():
    try:
        p = subprocess.run([RIVERMETRY, "batch", STATION, "--list-videos"], capture_output=True, text=True,
                           check=True)
    except (OSError, subprocess.CalledProcessError) as e:
        err = getattr(e, "stderr", "") or ""
        raise WorkflowError(f"`{RIVERMETRY} batch {STATION} --list-videos` failed: {e}\n{err}")
    names = [n.strip() for n in p.stdout.splitlines() if n.strip()]
    bad = [n for n in names if "/" in n or n.startswith(".")]
    if bad:
        raise WorkflowError(f"--list-videos printed names that cannot be folder names: {bad}")
    if len(set(names)) != len(names):
        raise WorkflowError("--list-videos printed a name twice")
    return names


VIDEOS = _list_videos()


def _res(rule, key, default):
    return int(config.get(f"{rule}_{key}", default))


workdir: OUT

wildcard_constraints:
    name="[^/]+",

localrules: all


# Every video's marker and the survey's are targets too: Snakemake does not rebuild a missing intermediate file whose
# consumer (collect) is up to date, so without them a deleted done.json would not rerun its step. `rivermetry batch
# --engine snakemake` removes the markers of the videos whose inputs changed before it starts Snakemake; the
# survey's marker is rewritten only when a survey stage ran, with the same content when nothing changed.
rule all:
    input:
        "survey/done.json",
        expand("videos/{name}/done.json", name=VIDEOS),
        "timeseries.csv",
        "report/station.html",


rule survey:
    output:
        "survey/done.json",
    log:
        "logs/survey.log",
    threads: _res("survey", "threads", 2)
    resources:
        mem_mb=_res("survey", "mem_mb", 4000),
        runtime=_res("survey", "runtime", 120),
    shell:
        "OMP_NUM_THREADS={threads} {RM} --step survey > {log} 2>&1"


# No ancient() on the survey marker: Snakemake 7.21 compares mtimes whatever --rerun-triggers says, but skips an
# input whose content checksum it recorded when the job ran and finds unchanged, so a touched or identically
# rewritten survey/done.json reruns nothing, a changed one (a new survey) reruns every video. (With ancient(),
# 7.21 runs only the survey even under --forceall.)
rule video:
    input:
        "survey/done.json",
    output:
        "videos/{name}/done.json",
    log:
        "logs/video/{name}.log",
    threads: _res("video", "threads", 1)
    resources:
        mem_mb=_res("video", "mem_mb", 2000),
        runtime=_res("video", "runtime", 60),
    shell:
        "OMP_NUM_THREADS={threads} {RM} --step video --video {wildcards.name:q} > {log} 2>&1"


rule collect:
    input:
        expand("videos/{name}/done.json", name=VIDEOS),
    output:
        "timeseries.csv",
        "report/station.html",
    log:
        "logs/collect.log",
    threads: _res("collect", "threads", 1)
    resources:
        mem_mb=_res("collect", "mem_mb", 1000),
        runtime=_res("collect", "runtime", 30),
    shell:
        "OMP_NUM_THREADS={threads} {RM} --step collect > {log} 2>&1"
