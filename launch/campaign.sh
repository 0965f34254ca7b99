#!/usr/bin/env bash
# The paper-protocol campaign (issue 14) from committed code only: a clean git worktree at a
# recorded commit, outputs outside it, two runs at a time, resumable (every step passes
# resume=true: run the same command again to continue).
#   bash launch/campaign.sh                 # every step, at the commit main points to now
#   COMMIT=<sha> bash launch/campaign.sh 1  # step 1 only, at that commit
#   METHODS=naive bash launch/campaign.sh 1 2
# Steps: 1 Table I seeds 0-2 (every method and type), 2 Table I seeds 3-4, 3 Fig. 7 (random and
# random_head, seeds 0-4). Then: make results-paper (export, tables, figures, REPORT quotes).
set -euo pipefail
METHODS=${METHODS:-naive,crlunsup_ewc,cdkd,llirl,dacorl,oracle}
JOBS=${JOBS:-2}
source "$(dirname "$0")/campaign_worktree.sh"
COMMON=(protocol=paper hydra/launcher=local hydra.launcher.n_jobs=$JOBS resume=true
        progress=false)
STEPS=" $* "
step() {
    local n=$1; shift
    if [ "$STEPS" != "  " ] && [[ "$STEPS" != *" $n "* ]]; then return 0; fi
    echo "== step $n at ${COMMIT:0:7}: $*" >&2
    "$PY" launch/train.py "$@"
}
step 1 -m +experiment=table1_navigation "${COMMON[@]}" method=$METHODS seed=0,1,2 \
    hydra.sweep.dir=$OUT/table1_navigation
step 2 -m +experiment=table1_navigation "${COMMON[@]}" method=$METHODS seed=3,4 \
    hydra.sweep.dir=$OUT/table1_navigation
step 3 -m +experiment=fig7_head_init "${COMMON[@]}" head_init=random,random_head seed=0,1,2,3,4 \
    hydra.sweep.dir=$OUT/fig7_head_init
