slurm: true
jobs: 8
max-status-checks-per-second: 1
latency-wait: 15
keep-going: true
rerun-incomplete: true
rerun-triggers: input
printshellcmds: true
