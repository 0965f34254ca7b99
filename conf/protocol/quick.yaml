# A tenth of the paper's training with the paper's number of tests (10 per task).
defaults:
  - /schema/protocol/protocol@_here_

name: quick
iterations_per_task: 100
eval_every: 10
