# a new head copies the head whose context centroid is nearest (default)
defaults:
  - /schema/head_init/head_init@_here_

name: nearest_head
