# @package _global_
# Table III and Fig. 9, Type I navigation: DaCoRL at one alpha per K_T (1-8), 5 learning
# seeds (8 alphas x 5 = 40 runs). Each alpha, by context detection alone with the default
# config (sigma, tasks.seed=0), on Table VII's log grid of alpha: among the alphas that give
# that K_T for the most learning seeds (0-4), the one nearest the log-middle of seed 0's
# range. Print them afresh after changing the config with: python -m analysis alphas. The
# analysis files each run under the K_T it ended with, whatever its alpha.
#   python launch/train.py -m +experiment=table3_contexts_type1
defaults:
  - override /env: navigation_type1
  - override /method: dacorl
  - override /protocol: paper

hydra:
  sweeper:
    params:
      context.alpha: 0,7.4131e-37,8.70964e-18,5.37032e-06,0.0123027,0.0316228,0.0416869,0.057544
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table3_contexts_type1
    subdir: ${protocol.name}/${env.name}/alpha${context.alpha}/seed${seed}
