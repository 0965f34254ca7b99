# @package _global_
# Navigation Type II: the puddles move (transition function), 6 task parameters (SPEC 1.2). REINFORCE by default.
defaults:
  - /env/env_schema@env
  - /algo: reinforce

env:
  name: navigation_type2
  family: navigation
  nav_type: 2
  horizon: 100

context:
  sigma: 0.4    # feature-space scale of the CRP likelihood; see README "Choices"
  alpha: 0.5
