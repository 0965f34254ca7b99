# CRL-Unsup (Lomonaco et al. 2020) with EWC: reward-based shift detection, consolidation on
# each detected shift, one plain network (SPEC 4). Reasons for the values: README "Choices".
defaults:
  - crlunsup_schema

name: crlunsup_ewc
assumes:
  task_labels: false
  num_contexts: false
long_window: 50               # Lomonaco et al.
short_window: 6               # Lomonaco et al.
cooldown: 50                  # = long_window: the long mean is all post-shift before a re-fire
threshold: null               # null = per_family[env.family].threshold
lambda_ewc: null              # null = per_family[env.family].lambda_ewc
per_family:
  navigation:
    # stationary diff never went below -1.9 (batch-return noise ~0.9) in a Naive quick run;
    # between-cluster shifts drop it by 3-40
    threshold: -3.0
    # one pair pulls ~20% of the RL gradient after a period's drift; SGD (lr 0.02) stays
    # stable on the stiffest weight up to ~55 stored pairs
    lambda_ewc: 0.5
  locomotion:
    # provisional until PPO lands: hopper returns span ~100 with noisier batches (terminations)
    threshold: -10.0
    # Fisher scales with returns^2 (|G| ~15 vs ~8) while PPO's gradient uses normalised
    # advantages: same relative pull as navigation
    lambda_ewc: 0.02
