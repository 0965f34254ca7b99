# Ray through the Hydra Ray launcher (optional extra: pip install -e '.[ray]', in its own venv:
# see README "Running at scale"). The plugin's own config is also called "ray", so this file
# spells it out instead of extending it (a defaults entry "ray" would name this file itself).
# Local: python launch/train.py -m hydra/launcher=ray ...
# An existing cluster: add hydra.launcher.ray.init.address=ray://<head>:10001
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null        # null: start a local Ray; or the address of a running cluster
  remote:
    num_cpus: 1          # one single-threaded job per CPU
