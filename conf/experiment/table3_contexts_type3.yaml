# @package _global_
# Table III and Fig. 9, Type III navigation: DaCoRL at one alpha per K_T (1-8), 5 learning
# seeds (8 alphas x 5 = 40 runs). Each alpha, by context detection alone with the default
# config (sigma, tasks.seed=0), on Table VII's log grid of alpha: among the alphas that give
# that K_T for the most learning seeds (0-4), the one nearest the log-middle of seed 0's
# range. Print them afresh after changing the config with: python -m analysis alphas. The
# analysis files each run under the K_T it ended with, whatever its alpha.
#   python launch/train.py -m +experiment=table3_contexts_type3
defaults:
  - override /env: navigation_type3
  - override /method: dacorl
  - override /protocol: paper

hydra:
  sweeper:
    params:
      context.alpha: 0,1.47911e-82,1.09648e-51,1.38038e-19,2.18776e-08,3.63078e-07,1.09648e-06,9.12011e-06
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table3_contexts_type3
    subdir: ${protocol.name}/${env.name}/alpha${context.alpha}/seed${seed}
