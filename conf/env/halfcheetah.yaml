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
# The blind rule between feature options (python -m analysis features; docs/hyperparameters.md
# "Feature scaling on locomotion") picks context.features=standardized here, with
# context.sigma=0.223872 context.alpha=0.0562341 (K_T / ARI 6.4 / 0.78 on tasks.seed=1, 5.4 / 0.67 on 0);
# a named option on the command line: the default stays the paper's Eq. 6 feature.
context:
  sigma: 0.0398107
  alpha: 1.77828e-17
