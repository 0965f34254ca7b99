# submitit's local executor with the SLURM preset's resources: for trying a SLURM sweep here.
defaults:
  - submitit_local

timeout_min: 1440
cpus_per_task: 1
mem_gb: 4
