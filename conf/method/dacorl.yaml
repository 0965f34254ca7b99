# DaCoRL: CRP context detection + expandable multi-head policy + distillation (SPEC 2).
defaults:
  - /schema/method/method@_here_

name: dacorl
# the composition (dacorl.registry pins it for this name; docs/extending.md)
context_model: crp
heads: expandable
guards: [distill]
assumes:
  task_labels: false
  num_contexts: false
kd_lambda: 0.001            # the rule of conf/experiment/select_kd_lambda.yaml
distill_current_head: true  # Eq. 13: every head, the trained one included (false: an ablation)
distill_states: 256         # states per iteration for the KL term (0 = all); unbiased subsample
