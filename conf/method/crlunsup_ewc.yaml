# CRL-Unsup (Lomonaco et al. 2020) with EWC: reward-based shift detection, one consolidation
# (theta*, Fisher of log pi on the last batch before the drop) per detected shift, one plain
# network (SPEC 4). What it does and how the values were chosen: docs/crlunsup.md.
defaults:
  - /schema/method/crlunsup@_here_

name: crlunsup_ewc
# the composition (dacorl.registry pins it for this name; docs/extending.md)
context_model: reward_shift
heads: single
guards: [ewc]
ewc_trigger: shift            # consolidate at each detected shift
assumes:
  task_labels: false
  num_contexts: false
long_window: 50               # Lomonaco et al.
short_window: 6               # Lomonaco et al.
cooldown: 50                  # = long_window: the long mean is all post-shift before a re-fire
threshold: null               # null = per_family[env.family].threshold
lambda_ewc: null              # null = per_family[env.family].lambda_ewc
# Chosen blind on the selection sequence tasks.seed=1 (learning seed 0, protocol=quick) by rules
# fixed before any result was read; no rule reads labels, change points or the number of
# clusters. threshold = -5 x 1.4826 x MAD(diff) of a lambda_ewc=0 run (2 significant figures);
# lambda_ewc = best R_bar_ave over a factor-10 grid (one extra step past an edge winner).
per_family:
  navigation:
    # navigation_type1, 50 tasks: MAD sigma of diff 0.85
    threshold: -4.2
    # grid {0.01, 0.1, 1, 10} + edge step 0.001: R_bar_ave -19.55 (0.001), -20.41 (0.01),
    # -21.86 (0.1), -23.83 (1), -25.07 (10); the lambda 0 reference gave -18.97 (EWC costs here)
    lambda_ewc: 0.001
  locomotion:
    # hopper, tasks.num_tasks=6: MAD sigma of diff 11.7
    threshold: -59.0
    # grid {0.1, 10} + edge step 0.01: R_bar_ave -14.53 (0.01), -15.62 (0.1), -21.60 (10);
    # the lambda 0 reference gave -15.88 (2 consolidations per run: a small, noisy difference)
    lambda_ewc: 0.01
