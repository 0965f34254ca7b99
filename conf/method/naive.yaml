# Naive: one plain network trained on every task in turn, no forgetting guard.
defaults:
  - /schema/method/method@_here_

name: naive
# the composition (dacorl.registry pins it for this name; docs/extending.md)
context_model: single
heads: single
guards: []
assumes:
  task_labels: false
  num_contexts: false
