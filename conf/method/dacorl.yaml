# DaCoRL: CRP context detection + expandable multi-head policy + distillation (SPEC 2).
defaults:
  - distill_method_schema

name: dacorl
assumes:
  task_labels: false
  num_contexts: false
kd_lambda: 1.0              # lambda of Eq. 14, in [0, 1]
distill_current_head: false # see README "Choices": with true, a new context's head cannot leave its copied teacher
distill_states: 256         # states per iteration for the KL term (0 = all); unbiased subsample
