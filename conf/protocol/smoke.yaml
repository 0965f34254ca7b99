# @package _global_
# A few tasks and iterations: an end-to-end check in seconds, for tests.
defaults:
  - /schema/protocol/protocol@protocol

protocol:
  name: smoke
  iterations_per_task: 4
  eval_every: 2

tasks:
  num_tasks: 6
  num_unseen: 6

eval:
  episodes: 2
  generalization_episodes: 4
