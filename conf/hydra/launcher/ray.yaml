# Ray through the Hydra Ray launcher (optional extra: pip install -e '.[ray]', in its own venv:
# see docs/scaling.md). The plugin's own config is also called "ray", so this file spells it out
# instead of extending it (a defaults entry "ray" would name this file itself).
# Local (a Ray started in the launcher's process): python launch/train.py -m hydra/launcher=ray ...
# A running cluster (ray start --head): add hydra.launcher.ray.init.address=<head>:6379, an
# absolute hydra.sweep.dir on storage every node sees, and resume=true (a retried job resumes).
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null        # null: start a local Ray; or the address of a running cluster
    # The launcher would otherwise set 75 MB, which ray.init refuses when it connects to a
    # running cluster (the cluster's own setting holds); a local Ray picks its default.
    object_store_memory: null
  remote:
    num_cpus: 1          # one single-threaded job per CPU
    max_retries: 3       # a job whose worker process dies runs again (Ray's default, spelled out)
