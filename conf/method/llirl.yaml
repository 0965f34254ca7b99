# LLIRL (Wang et al. 2021): CRP mixture of environment models fitted by one EM step per task,
# one plain policy network per cluster, no forgetting guard (SPEC 4, docs/llirl.md).
defaults:
  - /schema/method/llirl@_here_

name: llirl
# the composition (dacorl.registry pins it for this name; docs/extending.md)
context_model: env_models
heads: networks
guards: []
assumes:
  task_labels: false
  num_contexts: false
variant: product              # product: a task's likelihood is the product over windows (default); original: SPEC 4's mean (docs/llirl.md)
window: 4                     # H consecutive (raw state, action) pairs per model input (LLIRL)
window_stride: 1              # a window starts at every step (LLIRL's construct_env_io)
target: null                  # reward | next_state | both; null = targets[env.name or env.family]
targets:                      # what changes in the env: Type I reward, II transitions, III both
  navigation_type1: reward
  navigation_type2: next_state
  navigation_type3: both
  locomotion: reward          # MuJoCo target velocity changes the reward (LLIRL)
model_hidden: 200             # 2 x 200 ReLU MLP
sigma: 0.25                   # residual std of the likelihood (LLIRL's SIGMA)
concentration: 1.0            # CRP concentration (LLIRL's zeta)
model_lr: 0.001               # Adam; the M-step runs at model_lr x posterior (LLIRL's env_update)
model_batch: 32               # LLIRL's minibatch
init_epochs: 10               # nominal training of the first task's model (LLIRL's env_nominal_train)
shared_pool: 8192             # reservoir of the seen tasks' windows the shared initial model learns
