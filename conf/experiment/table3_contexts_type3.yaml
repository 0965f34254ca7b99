# @package _global_
# Table III and Fig. 9, Type III navigation: DaCoRL at one alpha per K_T (1-8), 5 learning
# seeds (8 alphas x 5 = 40 runs). Each alpha is the one that gives that K_T for the most
# seeds by context detection alone with the default config (sigma, tasks.seed=0); print them
# afresh after changing either with: python -m analysis alphas. The analysis files each run
# under the K_T it ended with, whatever its alpha.
#   python launch/train.py -m +experiment=table3_contexts_type3
defaults:
  - override /env: navigation_type3
  - override /method: dacorl
  - override /protocol: paper

hydra:
  sweeper:
    params:
      context.alpha: 0.016,0.049,0.326,0.69,0.758,0.801,0.815,0.853
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table3_contexts_type3
    subdir: ${protocol.name}/${env.name}/alpha${context.alpha}/seed${seed}
