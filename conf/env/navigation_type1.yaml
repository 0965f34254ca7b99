# @package _global_
# Navigation Type I: the goal changes (reward function), 2 task parameters (SPEC 1.2). REINFORCE by default.
defaults:
  - /schema/env/env@env
  - /algo: reinforce

env:
  name: navigation_type1
  family: navigation
  nav_type: 1
  horizon: 100

# sigma, alpha: the detector setting whose partition of the selection sequence tasks.seed=1
# (features only, learning seeds 0-4) is most probable under its own CRP mixture (python -m
# analysis sigmas; docs/hyperparameters.md). Mean K_T / ARI there 4.8 / 0.94; on the tables'
# tasks.seed=0 4.6 / 0.96. Was 0.25 / 0.5 (a rule that read K = 4).
context:
  sigma: 0.0707946
  alpha: 0.00177828
