# DaCoRL: CRP context detection + expandable multi-head policy + distillation (SPEC 2).
defaults:
  - distill_method_schema

name: dacorl
assumes:
  task_labels: false
  num_contexts: false
kd_lambda: 1.0              # lambda of Eq. 14, in [0, 1]
distill_current_head: true  # Eq. 13 sums over all K_t heads, the current one included
distill_states: 256         # states per iteration for the KL term (0 = all); unbiased subsample
