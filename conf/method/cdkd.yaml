# CDKD (IQ, Zhang et al. 2022, adapted to policy gradients): sequential k-means with K fixed in
# advance on the task features, K heads from the first period, DaCoRL's distillation (SPEC 4).
defaults:
  - cdkd_schema

name: cdkd
assumes:
  task_labels: false
  num_contexts: true          # K is given
num_contexts: null            # K; null = num_contexts_per_env[env.name]
# K = the number of generating clusters of the task sequence (4 on every env: tasks.cluster_sizes
# has 4 entries): CDKD assumes K known, as the Oracle assumes the labels. Not read from any
# method's result. A sequence with another number of clusters calls for method.num_contexts=K.
num_contexts_per_env:
  navigation_type1: 4
  navigation_type2: 4
  navigation_type3: 4
  hopper: 4
  halfcheetah: 4
  ant: 4
kd_lambda: 1.0                # as DaCoRL
distill_current_head: false # see README "Choices": with true, a new context's head cannot leave its copied teacher
distill_states: 256
