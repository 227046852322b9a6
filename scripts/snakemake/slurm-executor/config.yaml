# Snakemake 7.21 profile: Slurm through Snakemake's own --slurm executor (docs/batch_engines.md).
# Works without slurmdbd (sacct fails, the executor falls back to `scontrol show jobid`), but: $USER must be
# set, each job runs Snakemake twice (sbatch, then srun inside), and Ctrl-C leaves the submitted jobs running
# (scancel them yourself). scripts/snakemake/slurm (sbatch + a status script) has none of these.
slurm: true
jobs: 8
# more than 1 is reset to 0.03 (one status round per 33 s) by 7.21's --slurm
max-status-checks-per-second: 1
latency-wait: 15
keep-going: true
rerun-incomplete: true
rerun-triggers: input
printshellcmds: true
