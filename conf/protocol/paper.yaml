# The paper's protocol: 1,000 policy iterations per task, a test on all tasks every 100.
defaults:
  - protocol_schema

name: paper
iterations_per_task: 1000
eval_every: 100
