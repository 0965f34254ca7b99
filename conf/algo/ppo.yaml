# PPO, the paper's Table X (and LLIRL): Adam 1e-3, 5 epochs over the full batch of 16 episodes
# (no minibatches), clip 0.2, gamma 0.95, GAE lambda 1, normalised advantages, LLIRL's linear
# feature baseline (ridge 1e-5) refitted every iteration, gradient norm clipped to 1.0 at every
# epoch (LLIRL's `learner.step(..., clip=True)`).
defaults:
  - /schema/algo/ppo@_here_

name: ppo
hidden: 200
gamma: 0.95
batch_episodes: 16
lr: 0.001
optimizer: adam
epochs: 5
clip: 0.2
gae_lambda: 1.0
normalize_advantages: true
baseline_ridge: 1.0e-5
max_grad_norm: 1.0   # 0 = no clipping
