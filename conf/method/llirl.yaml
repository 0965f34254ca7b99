# LLIRL (Wang et al. 2021): CRP mixture of environment models fitted by one EM step per task,
# one plain policy network per cluster, no forgetting guard (SPEC 4).
defaults:
  - llirl_schema

name: llirl
assumes:
  task_labels: false
  num_contexts: false
window: 4                     # H consecutive (state, action) pairs per model input (LLIRL)
window_stride: 4              # non-overlapping windows: every step once, 1/4 of the cost
target: null                  # reward | next_state | both; null = targets[env.name or env.family]
targets:                      # what changes in the env: Type I reward, II transitions, III both
  navigation_type1: reward
  navigation_type2: next_state
  navigation_type3: both
  locomotion: reward          # MuJoCo target velocity changes the reward (LLIRL)
model_hidden: 200             # 2 x 200 ReLU MLP
sigma: 0.25                   # residual std of the likelihood (LLIRL's SIGMA)
concentration: 1.0            # CRP concentration (LLIRL's zeta)
model_lr: 0.001               # Adam, x each cluster's posterior, one epoch per M-step
model_batch: 32               # LLIRL's minibatch
min_posterior: 0.001          # M-step skips models under this posterior (they'd move < 1e-6)
test_windows: 32              # windows per test task for test-time inference (cost, see README)
