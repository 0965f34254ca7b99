# The paper's protocol: 1,000 policy iterations per task, a test on all tasks every 100.
defaults:
  - /schema/protocol/protocol@_here_

name: paper
iterations_per_task: 1000
eval_every: 100
