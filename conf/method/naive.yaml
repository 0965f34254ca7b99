# Naive: one plain network trained on every task in turn, no forgetting guard.
defaults:
  - method_schema

name: naive
assumes:
  task_labels: false
  num_contexts: false
