# SLURM through submitit: python launch/train.py -m hydra/launcher=slurm hydra.launcher.partition=cpu ...
# Jobs checkpoint at every test; a requeued job (timeout or preemption) resumes from its
# checkpoint in the same run directory (SLURM_RESTART_COUNT is set).
defaults:
  - submitit_slurm

partition: null
timeout_min: 1440        # per job; a paper-protocol MuJoCo run is many hours
cpus_per_task: 1         # one thread per process is fastest for these networks
mem_gb: 6               # an Ant quick run peaked at 4.5 GB (docs/scaling.md)
array_parallelism: 256   # jobs of the array running at once
max_num_timeout: 10      # requeue up to 10 times on timeout
signal_delay_s: 120      # USR1 this long before the time limit: submitit requeues
additional_parameters:
  requeue: true          # SLURM may requeue the job on preemption
