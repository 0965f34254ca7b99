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

tracking:
  # MuJoCo envs: one test episode per period rendered off-screen (EGL/OSMesa) into run.rrd as
  # JPEG frames at behaviour/video (docs/record.md). Size budget: <= max_kb kB per period
  # (frames are dropped, every other one, until they fit): a 50-task run adds <= 6 MB. No
  # result changes; off: tracking.video.enabled=false.
  video:
    enabled: true
    width: 160         # pixels, in [16, 1024]
    height: 120
    max_frames: 40     # per episode, evenly spaced over it (the first and last kept)
    jpeg_quality: 60   # in [1, 95]
    max_kb: 120        # per period (~3 kB a frame at 160 x 120, quality 60)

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
