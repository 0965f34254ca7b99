# CDKD (IQ, Zhang et al. 2022, adapted to policy gradients): sequential k-means with K fixed in
# advance on the task features, K heads from the first period, DaCoRL's distillation (SPEC 4).
defaults:
  - /schema/method/cdkd@_here_

name: cdkd
# the composition (dacorl.registry pins it for this name; docs/extending.md)
context_model: kmeans
heads: fixed
guards: [distill]
assumes:
  task_labels: false
  num_contexts: true          # K is given
# K: auto = the number of contexts DaCoRL's detector forms on this sequence with the same
# context.alpha, context.sigma and exploration stream (paper l.485); an integer fixes K.
num_contexts: auto
kd_lambda: 0.001            # the rule of conf/experiment/select_kd_lambda.yaml
distill_current_head: true  # Eq. 13: every head, the trained one included
distill_states: 256
