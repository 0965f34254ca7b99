# Ray through the Hydra Ray launcher (optional extra: pip install -e '.[ray]').
# Local: python launch/train.py -m hydra/launcher=ray ...
# An existing cluster: add hydra.launcher.ray.init.address=ray://<head>:10001
defaults:
  - ray

ray:
  init:
    address: null        # null: start a local Ray; or the address of a running cluster
  remote:
    num_cpus: 1          # one single-threaded job per CPU
