#!/usr/bin/env bash
# The sweeps behind analysis/REPORT.md, at protocol=quick, in priority order, on
# both cores (hydra/launcher=local). Every step passes resume=true, so running this script
# again skips finished runs and continues interrupted ones: stop it at any time and rerun.
#   bash launch/reproduce.sh            # all steps
#   bash launch/reproduce.sh 3 4        # only steps 3 and 4
# What is left: python -m analysis status outputs/<experiment>
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
COMMON="protocol=quick hydra/launcher=local resume=true"

step() {  # step N command...: run step N when it is selected
    local n=$1; shift
    if [ -n "${STEPS:-}" ] && [[ " $STEPS " != *" $n "* ]]; then return 0; fi
    echo "== step $n: $*" >&2
    "$@"
}
STEPS="$*"

# 1. Sensitivity of DaCoRL to sigma and lambda on Type I, on the selection task sequence
#    tasks.seed=1 (the tables use tasks.seed=0): first, so that its rule can act on the defaults.
step 1 $PY launch/train.py -m +experiment=sensitivity_type1 $COMMON context.sigma=0.15,0.25,0.4
step 1 $PY launch/train.py -m +experiment=sensitivity_type1 $COMMON method.kd_lambda=0.25,0.5
# 2. Table I (and IV, V, VI, VIII, Figs. 3, 4), learning seeds 0-2 of every method.
step 2 $PY launch/train.py -m +experiment=table1_navigation $COMMON seed=0,1,2
# 3. Table I, learning seeds 3-4.
step 3 $PY launch/train.py -m +experiment=table1_navigation $COMMON seed=3,4
# 4. Fig. 7: the two other head inits (nearest_head is Table I's DaCoRL), learning seed 0.
step 4 $PY launch/train.py -m +experiment=fig7_head_init $COMMON head_init=random,random_head seed=0
# 5. Fig. 7, learning seeds 1-2.
step 5 $PY launch/train.py -m +experiment=fig7_head_init $COMMON head_init=random,random_head seed=1,2
# 6. MuJoCo, what fits here: every method, learning seed 0, on the first 10 of the 50 tasks of
#    Hopper and HalfCheetah (labelled so in Table II). The full Table II: see analysis/REPORT.md.
step 6 $PY launch/train.py -m +experiment=table2_mujoco $COMMON env=hopper,halfcheetah seed=0 \
    tasks.num_tasks=10 hydra.sweep.dir=outputs/table2_mujoco_first10
# 7. Table III and Fig. 9: DaCoRL at one alpha per K_T, learning seed 0, then 1-2, then 3-4.
for seeds in 0 1,2 3,4; do
    for k in 1 2 3; do
        step 7 $PY launch/train.py -m +experiment=table3_contexts_type$k $COMMON seed=$seeds
    done
done
# 8. Fig. 7, learning seeds 3-4.
step 8 $PY launch/train.py -m +experiment=fig7_head_init $COMMON head_init=random,random_head seed=3,4
