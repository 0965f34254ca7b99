# @package _global_
# Table II (and the MuJoCo columns of Tables IV, V, VI, VIII; Figs. 5, 6): every method on
# Hopper, HalfCheetah and Ant, 5 learning seeds, one dynamic environment (tasks.seed=0).
#   python launch/train.py -m +experiment=table2_mujoco                # 6 x 3 x 5 = 90 runs
# A command-line value of a swept key (env, method, seed) replaces the list below.
defaults:
  - override /protocol: paper

hydra:
  sweeper:
    params:
      env: hopper,halfcheetah,ant
      method: naive,crlunsup_ewc,cdkd,llirl,dacorl,oracle
      seed: 0,1,2,3,4
  sweep:
    dir: outputs/table2_mujoco
    subdir: ${protocol.name}/${env.name}/${method.name}/seed${seed}
