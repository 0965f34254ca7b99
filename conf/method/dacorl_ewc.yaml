# Ablation: DaCoRL with EWC in place of distillation. One consolidation per task boundary
# (Fisher of log pi on the task's last batch, at the parameters that collected it);
# lambda_ewc null = CRL-Unsup's blind-chosen value for env.family (per_family).
defaults:
  - dacorl
  - _self_

name: dacorl_ewc
guards: [ewc]
ewc_trigger: period
