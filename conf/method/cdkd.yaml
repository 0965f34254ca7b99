# CDKD (IQ, Zhang et al. 2022, adapted to policy gradients): sequential k-means with K fixed in
# advance on the task features, K heads from the first period, DaCoRL's distillation (SPEC 4).
defaults:
  - cdkd_schema

name: cdkd
assumes:
  task_labels: false
  num_contexts: true          # K is given
num_contexts: null            # K; null = num_contexts_per_env[env.name]
# K = the number of contexts DaCoRL's detector finds on the env with its default context.alpha /
# context.sigma (conf/env), tasks.seed 0: the most frequent K_T over learning seeds 0-4
# (type I: 5,4,4,5,4; type II: 5,4,4,4,4; type III: 5,7,5,5,5). Changing context.alpha or
# tasks.seed calls for method.num_contexts=K.
# MuJoCo (conf/env sigma calibration, alpha 0.5): hopper 4,5,4,7,3; halfcheetah 4,4,4,5,4;
# ant 3,7,3,4,4 (3 and 4 tie: the median, 4).
num_contexts_per_env:
  navigation_type1: 4
  navigation_type2: 4
  navigation_type3: 5
  hopper: 4
  halfcheetah: 4
  ant: 4
kd_lambda: 1.0                # as DaCoRL
distill_current_head: false # see README "Choices": with true, a new context's head cannot leave its copied teacher
distill_states: 256
