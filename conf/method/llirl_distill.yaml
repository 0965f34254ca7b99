# Ablation: LLIRL with DaCoRL's distillation guard: the policy network trained in a period is
# distilled toward its period-start snapshot (Eq. 13 over its one head), weight kd_lambda.
defaults:
  - llirl
  - _self_

name: llirl_distill
guards: [distill]
