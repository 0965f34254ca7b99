# @package _global_
# Table III and Fig. 9, Type I navigation: DaCoRL at one alpha per K_T (1-8), 5 learning
# seeds (8 alphas x 5 = 40 runs). Each alpha is the one that gives that K_T for the most
# seeds by context detection alone with the default config (sigma, tasks.seed=0); print them
# afresh after changing either with: python -m analysis alphas. The analysis files each run
# under the K_T it ended with, whatever its alpha.
#   python launch/train.py -m +experiment=table3_contexts_type1
defaults:
  - override /env: navigation_type1
  - override /method: dacorl
  - override /protocol: paper

hydra:
  sweeper:
    params:
      context.alpha: 0,0.004,0.21,0.453,0.671,0.778,0.804,0.772
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table3_contexts_type1
    subdir: ${protocol.name}/${env.name}/alpha${context.alpha}/seed${seed}
