# @package _global_
# Table III and Fig. 9, Type II navigation: DaCoRL at one alpha per K_T (1, 3-8; no alpha
# gives K_T=2 here), 5 learning seeds (7 alphas x 5 = 35 runs). Each alpha is the one that gives that K_T for the most
# seeds by context detection alone with the default config (sigma, tasks.seed=0); print them
# afresh after changing either with: python -m analysis alphas. The analysis files each run
# under the K_T it ended with, whatever its alpha.
#   python launch/train.py -m +experiment=table3_contexts_type2
defaults:
  - override /env: navigation_type2
  - override /method: dacorl
  - override /protocol: paper

hydra:
  sweeper:
    params:
      context.alpha: 0.045,0.211,0.375,0.629,0.845,0.833,0.853
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table3_contexts_type2
    subdir: ${protocol.name}/${env.name}/alpha${context.alpha}/seed${seed}
