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
model_lr: 0.001               # Adam; the M-step moves each model by posterior x its fit
model_batch: 32               # LLIRL's minibatch (task windows per step)
holdout: 0.3                  # share of a task's windows held out to score the fits (LLIRL's Task: 0.7 train)
fit_epochs: 2                 # E-step fit of each candidate component (1 does not open new clusters)
fit_clusters: 1               # existing clusters fitted per task (highest posterior as they are)
replay_windows: 2048          # a cluster's own windows kept (newest) to anchor its fits
replay_batch: 32              # own windows added to each of a cluster model's minibatches
test_windows: 32              # windows per test task for test-time inference (cost, see README)
