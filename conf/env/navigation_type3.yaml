# @package _global_
# Navigation Type III: goal and puddles change, 8 task parameters (SPEC 1.2). REINFORCE by default.
defaults:
  - /schema/env/env@env
  - /algo: reinforce

env:
  name: navigation_type3
  family: navigation
  nav_type: 3
  horizon: 100

# sigma, alpha: the detector setting whose partition of the selection sequence tasks.seed=1
# (features only, learning seeds 0-4) is most probable under its own CRP mixture (python -m
# analysis sigmas; docs/hyperparameters.md). Mean K_T / ARI there 4.0 / 1.00; on the tables'
# tasks.seed=0 3.0 / 0.72. Was 0.4 / 0.5 (a rule that read K = 4).
context:
  sigma: 0.0562341
  alpha: 3.16228e-36
