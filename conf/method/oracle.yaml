# Oracle: DaCoRL with the detector replaced by the generating-cluster labels (K_T = 4).
defaults:
  - /schema/method/method@_here_

name: oracle
# the composition (dacorl.registry pins it for this name; docs/extending.md)
context_model: labels
heads: expandable
guards: [distill]
assumes:
  task_labels: true
  num_contexts: false
kd_lambda: 0.001            # the rule of conf/experiment/select_kd_lambda.yaml
distill_current_head: true  # Eq. 13: every head, the trained one included (false: an ablation)
distill_states: 256
