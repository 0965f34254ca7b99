# @package _global_
# HalfCheetah: -|v_x - v_g|, v_g in [0, 2], 20 + 1 observation dims (SPEC 1.3). PPO by default.
defaults:
  - /schema/env/env@env
  - /algo: ppo

env:
  name: halfcheetah
  family: locomotion
  nav_type: 0
  horizon: 100

tasks:
  min_center_distance: 0.15   # normalised units: 4 centres of a 1-D parameter must fit in [0, 1]

# sigma, alpha: the detector setting whose partition of the selection sequence tasks.seed=1
# (features only, learning seeds 0-4) is most probable under its own CRP mixture (python -m
# analysis sigmas; docs/hyperparameters.md). Mean K_T / ARI there 7.0 / 0.72; on the tables'
# tasks.seed=0 5.8 / 0.71. Was 0.3 / 0.5 (a rule that read K = 4).
context:
  sigma: 0.0398107
  alpha: 1.77828e-17
