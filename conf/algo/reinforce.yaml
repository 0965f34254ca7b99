# REINFORCE, the paper's Table IX (and LLIRL): SGD 0.02, 1 epoch, 16 episodes, gamma 0.95,
# gradient-norm clip 1.0, no baseline. algo.baseline=linear is a named variant (LLIRL's linear
# feature baseline, as its PPO has; dacorl/algos/reinforce.py), never the tables' runs.
defaults:
  - /schema/algo/reinforce@_here_

name: reinforce
hidden: 200
gamma: 0.95
batch_episodes: 16
lr: 0.02
optimizer: sgd
max_grad_norm: 1.0
baseline: none          # none | linear
baseline_ridge: 1.0e-5  # the linear baseline's ridge (PPO's)
