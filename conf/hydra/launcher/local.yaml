# Local parallel sweeps: one single-threaded process per job (joblib/loky).
# python launch/train.py -m hydra/launcher=local seed=0,1,2,3
defaults:
  - joblib

n_jobs: -1        # one job per core
prefer: processes
