# @package _global_
# Fig. 7: DaCoRL with the three output-head initialisations on the three navigation types,
# 5 learning seeds (3 x 3 x 5 = 45 runs). The nearest_head runs repeat Table I's DaCoRL runs
# (same config, so the analysis counts each only once); the sweep stays self-contained.
#   python launch/train.py -m +experiment=fig7_head_init
defaults:
  - override /protocol: paper
  - override /method: dacorl

hydra:
  sweeper:
    params:
      env: navigation_type1,navigation_type2,navigation_type3
      head_init: random,random_head,nearest_head
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/fig7_head_init
    subdir: ${protocol.name}/${env.name}/${head_init.name}/seed${seed}
