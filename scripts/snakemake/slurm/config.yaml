# Snakemake 7.21 profile: Slurm through the generic cluster interface (one sbatch per job, one Snakemake per
# job, no srun; no need for accounting, sacct or $USER; Ctrl-C scancels the submitted jobs).
# 7.21 polls cluster jobs every 10 s whatever max-status-checks-per-second says (1 s when the environment has
# CI=true). Partition, account, QOS: add --partition=... --account=... to the sbatch line (a copy of this
# profile per cluster). docs/batch_engines.md.
cluster: >-
  mkdir -p logs/slurm &&
  sbatch --parsable --job-name=smk-{rule} --cpus-per-task={threads} --mem={resources.mem_mb}
  --time={resources.runtime} --output=logs/slurm/{rule}-%j.out
cluster-status: slurm_status.py
cluster-cancel: scancel
jobs: 8
max-status-checks-per-second: 2
latency-wait: 15
keep-going: true
rerun-incomplete: true
rerun-triggers: input
printshellcmds: true
