# @package _global_
# The rule that sets method.kd_lambda (lambda of Eq. 14) for DaCoRL, and with it Oracle and
# CDKD, written down before any of these runs was made (2026-12-16):
#   kd_lambda = the grid value with the highest R_bar_ave of DaCoRL averaged over navigation
#   Types I-III, at the paper's protocol (1,000 iterations per task, a test every 100) on the
#   first 10 tasks of the selection sequence tasks.seed=1, learning seed 0, every other key at
#   its default (the current head distilled, Eq. 13); a difference under 0.1 goes to the larger
#   lambda (the stronger guard). Grid: 0.001, 0.01, 0.1, 1. Nothing here reads the true labels
#   or the number of generating clusters; the tables use tasks.seed=0.
#   python launch/train.py -m +experiment=select_kd_lambda      # 3 types x 4 lambdas = 12 runs
# The analysis files these runs under sensitivity (their tasks.seed is not the tables').
defaults:
  - override /method: dacorl
  - override /protocol: paper

tasks:
  seed: 1
  num_tasks: 10

hydra:
  sweeper:
    params:
      env: navigation_type1,navigation_type2,navigation_type3
      method.kd_lambda: 0.001,0.01,0.1,1.0
      seed: 0
  sweep:
    dir: outputs/select_kd_lambda
    subdir: ${env.name}/lambda${method.kd_lambda}/seed${seed}
