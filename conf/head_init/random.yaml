# a new head gets fresh random weights
defaults:
  - /schema/head_init/head_init@_here_

name: random
