# @package _global_
# Navigation Type III: goal and puddles change, 8 task parameters (SPEC 1.2). REINFORCE by default.
defaults:
  - /env/env_schema@env
  - /algo: reinforce

env:
  name: navigation_type3
  family: navigation
  nav_type: 3
  horizon: 100

context:
  sigma: 0.4    # feature-space scale of the CRP likelihood; see README "Choices"
  alpha: 0.5
