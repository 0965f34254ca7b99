# a new head copies a uniformly chosen existing head
defaults:
  - /schema/head_init/head_init@_here_

name: random_head
