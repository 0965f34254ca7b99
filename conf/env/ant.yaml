# @package _global_
# Ant: 1 - 3|v_x - v_g|, v_g in [0, 0.5], 111 + 1 observation dims (SPEC 1.3). PPO by default.
defaults:
  - /env/env_schema@env
  - /algo: ppo

env:
  name: ant
  family: locomotion
  nav_type: 0
  horizon: 100

tasks:
  min_center_distance: 0.15   # normalised units: 4 centres of a 1-D parameter must fit in [0, 1]

# sigma calibrated on the random-policy features of tasks.seed=0 (cluster_std 0.05, clusters
# 12/12/12/14) so that alpha 0.5 finds about the 4 generating clusters:
# K_T at alpha 0.5 for learning seeds 0-4: 3, 7, 3, 4, 4 (ARI 0.34).
# See README "Choices".
context:
  sigma: 0.24
  alpha: 0.5
