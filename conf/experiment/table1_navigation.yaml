# @package _global_
# Table I (and the navigation columns of Tables IV, V, VI, VIII; Figs. 3, 4): every method on
# the three navigation types, 5 learning seeds, one dynamic environment (tasks.seed=0).
#   python launch/train.py -m +experiment=table1_navigation            # 6 x 3 x 5 = 90 runs
#   python launch/train.py -m +experiment=table1_navigation protocol=smoke method=dacorl
# A command-line value of a swept key (env, method, seed) replaces the list below.
defaults:
  - override /protocol: paper

hydra:
  sweeper:
    params:
      env: navigation_type1,navigation_type2,navigation_type3
      method: naive,crlunsup_ewc,cdkd,llirl,dacorl,oracle
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table1_navigation
    subdir: ${protocol.name}/${env.name}/${method.name}/seed${seed}
