# Ablation: DaCoRL without its forgetting guard (no distillation at all). The same as
# `method=dacorl method.name=dacorl_no_distill method.guards=[]` on the command line.
defaults:
  - dacorl
  - _self_

name: dacorl_no_distill
guards: []
