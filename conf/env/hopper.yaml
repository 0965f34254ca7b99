# @package _global_
# Hopper: 1 - 4|v_x - v_g|, v_g in [0, 1], 11 + 1 observation dims (SPEC 1.3). PPO by default.
defaults:
  - /env/env_schema@env
  - /algo: ppo

env:
  name: hopper
  family: locomotion
  nav_type: 0
  horizon: 100

tasks:
  min_center_distance: 0.15   # normalised units: 4 centres of a 1-D parameter must fit in [0, 1]

# sigma by the detection-only rule on the selection sequence tasks.seed=1 (the tables use
# tasks.seed=0): the widest alpha interval giving K_T = 4 generating clusters, mean over
# learning seeds 0-4 (python -m analysis sigmas). K_T at alpha 0.5 there:
# 16, 15, 15, 13, 11 (ARI 0.19).
# (Until 2026-12-13: 0.42, set on tasks.seed=0.) See README "Choices".
context:
  sigma: 0.3
  alpha: 0.5
