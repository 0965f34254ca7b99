# REINFORCE, the paper's Table IX (and LLIRL): SGD 0.02, 1 epoch, 16 episodes, gamma 0.95,
# gradient-norm clip 1.0, no baseline.
defaults:
  - /schema/algo/algo@_here_

name: reinforce
hidden: 200
gamma: 0.95
batch_episodes: 16
lr: 0.02
optimizer: sgd
max_grad_norm: 1.0
