# a new head copies a uniformly chosen existing head
defaults:
  - head_init_schema

name: random_head
