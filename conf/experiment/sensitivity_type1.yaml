# @package _global_
# Sensitivity of DaCoRL to the CRP likelihood scale sigma and the distillation weight lambda
# (Eq. 14) on Type I navigation, on the selection task sequence tasks.seed=1: the tables are
# evaluated on tasks.seed=0, so nothing here is chosen on them. Vary one key at a time:
#   python launch/train.py -m +experiment=sensitivity_type1 context.sigma=0.15,0.25,0.4
#   python launch/train.py -m +experiment=sensitivity_type1 method.kd_lambda=0.25,0.5
# (2 learning seeds each; 10 runs for both commands). The analysis files these runs under
# sensitivity.{md,tex,csv}, never in the main tables (their tasks.seed is not the default).
defaults:
  - override /env: navigation_type1
  - override /method: dacorl
  - override /protocol: paper

tasks:
  seed: 1

hydra:
  sweeper:
    params:
      seed: 0,1
  sweep:
    dir: outputs/sensitivity_type1
    subdir: ${protocol.name}/sigma${context.sigma}_lambda${method.kd_lambda}/seed${seed}
