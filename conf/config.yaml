# Main config of launch/train.py. Groups: env (selects its base algorithm), method, head_init,
# protocol. Keys that outside scripts override: seed, tasks.seed, tasks.num_tasks,
# protocol.iterations_per_task, protocol.eval_every, context.alpha, context.sigma,
# method.kd_lambda, eval.episodes.
defaults:
  - config_schema
  - env: navigation_type1
  - method: dacorl
  - head_init: nearest_head
  - protocol: quick
  - _self_

seed: 0          # learning seed: networks, rollouts (the task sequence has tasks.seed)
progress: true   # terminal progress bar (stderr, only on a terminal; never in the log file)

hydra:
  # .hydra/ is written by launch/train.py into a fresh run directory only: Hydra's own writing
  # would rewrite a finished run's .hydra/ on every refused or skipped command
  output_subdir: null
  run:
    dir: outputs/runs/${env.name}/${method.name}/${now:%Y-%m-%d_%H-%M-%S}_seed${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${env.name}_${method.name}_seed${seed}
  callbacks:
    validate:
      _target_: dacorl.hydra_callbacks.ValidateBeforeRun
