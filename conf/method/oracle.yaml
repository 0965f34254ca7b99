# Oracle: DaCoRL with the detector replaced by the generating-cluster labels (K_T = 4).
defaults:
  - distill_method_schema

name: oracle
assumes:
  task_labels: true
  num_contexts: false
kd_lambda: 1.0
distill_current_head: false # see README "Choices": with true, a new context's head cannot leave its copied teacher
distill_states: 256
