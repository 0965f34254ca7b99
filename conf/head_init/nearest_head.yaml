# a new head copies the head whose context centroid is nearest (default)
defaults:
  - head_init_schema

name: nearest_head
