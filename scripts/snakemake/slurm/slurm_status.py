#!/usr/bin/env python3
"""Snakemake --cluster-status for Slurm: prints success, failed or running for one job id.

Works with and without accounting: sacct first (clusters with slurmdbd), then `scontrol show job` (jobs stay
there MinJobAge seconds after they end, 300 by default); a job neither knows is reported as success, so that
Snakemake checks the job's outputs itself (reporting `failed` would make it delete finished outputs).
A Slurm that does not answer (a timeout) gives `running`: Snakemake asks again at the next poll.
"""
import re
import subprocess
import sys

RUNNING = {"PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "REQUEUED", "REQUEUE_FED", "REQUEUE_HOLD",
           "RESIZING", "SUSPENDED", "SIGNALING", "STAGE_OUT", "STOPPED", "RESV_DEL_HOLD", "SPECIAL_EXIT"}


def run(cmd):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        return None, str(e)
    return (p.stdout if p.returncode == 0 else None), p.stderr


def state_of(jobid):
    out, _ = run(["sacct", "-n", "-X", "-P", "-j", jobid, "-o", "State"])
    if out and out.strip():
        return out.split()[0]  # "CANCELLED by 0" -> CANCELLED
    out, err = run(["scontrol", "-o", "show", "job", jobid])
    if out:
        m = re.search(r"\bJobState=(\w+)", out)
        if m:
            return m.group(1)
    if "Invalid job id" in (err or ""):
        return "UNKNOWN"
    return "NO_ANSWER"


def main():
    if len(sys.argv) != 2:
        print("usage: slurm_status.py JOBID", file=sys.stderr)
        return 2
    jobid = sys.argv[1].split(";")[0].strip()  # sbatch --parsable prints "id[;cluster]"
    s = state_of(jobid)
    if s == "COMPLETED" or s == "UNKNOWN":
        print("success")
    elif s in RUNNING or s == "NO_ANSWER":
        print("running")
    else:  # FAILED CANCELLED TIMEOUT OUT_OF_MEMORY NODE_FAIL BOOT_FAIL DEADLINE PREEMPTED
        print("failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
