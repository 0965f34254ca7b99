# a new head gets fresh random weights
defaults:
  - head_init_schema

name: random
