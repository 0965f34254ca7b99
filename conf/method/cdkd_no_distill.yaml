# Ablation: CDKD without distillation: k-means contexts and K heads, no forgetting guard.
defaults:
  - cdkd
  - _self_

name: cdkd_no_distill
guards: []
