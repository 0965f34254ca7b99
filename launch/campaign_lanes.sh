#!/usr/bin/env bash
# The paper-protocol campaign (issue 14) as lanes: each lane takes the next job of one ordered
# list that is neither finished (summary.json) nor claimed by another lane (a flock), runs
# it resumably, and repeats; a lane that finishes early takes the next job rather than idling
# while the other lane has a queue. Start one lane per core:
#   COMMIT=<sha> bash launch/campaign_lanes.sh &   COMMIT=<sha> bash launch/campaign_lanes.sh &
# KINDS=table1,table2,fig7 (default: all) restricts a lane to some of the list, so that one
# part may run at another commit. UNTIL=<kind> ends the lane where the list first reaches a job
# of that kind (every job before it is then finished or another lane's), so that the rest may
# follow at another commit: e.g. UNTIL=table2 for the navigation lanes, then KINDS=table2 lanes
# at a later commit started with WAIT=<pid of a navigation lane>. WAIT=<pid> first waits for
# that process to end. Touch $ROOT/STOP to end the lanes after their current runs; SIGTERM a run
# to checkpoint it (exit 75), which also ends its lane. PUBLISHED=<a results directory's
# runs.csv> also skips the runs finished and published there, so that a machine whose out/ is
# gone (runs are not kept between machines) goes on where the published campaign stands. Same
# worktree discipline as launch/campaign.sh; same order of work.
set -uo pipefail
if [ -n "${PUBLISHED:-}" ] && [ ! -f "$PUBLISHED" ]; then
    echo "$(basename "$0"): PUBLISHED=$PUBLISHED is not a file (a results directory's runs.csv)" >&2; exit 2
fi
[ -n "${WAIT:-}" ] && while kill -0 "$WAIT" 2>/dev/null; do sleep 20; done
source "$(dirname "$0")/campaign_worktree.sh"
CLAIMS=$ROOT/claims
mkdir -p "$CLAIMS"

# The order of work: Table I seeds 0-2 (Type I, then Types II and III); the first
# paper-protocol MuJoCo point (issue 20: HalfCheetah, seed 0, four methods); Table I seeds 3-4;
# then Fig. 7.
jobs() {
    local m e s h methods="naive crlunsup_ewc cdkd llirl dacorl oracle"
    for s in 0 1 2; do for m in $methods; do echo "table1 navigation_type1 $m $s"; done; done
    for s in 0 1 2; do for e in navigation_type2 navigation_type3; do
        for m in $methods; do echo "table1 $e $m $s"; done; done; done
    for m in dacorl oracle naive llirl; do echo "table2 halfcheetah $m 0"; done
    for s in 3 4; do for e in navigation_type1 navigation_type2 navigation_type3; do
        for m in $methods; do echo "table1 $e $m $s"; done; done; done
    for s in 0 1 2 3 4; do for e in navigation_type1 navigation_type2 navigation_type3; do
        for h in random random_head; do echo "fig7 $e $h $s"; done; done; done
}

KINDS=${KINDS:-table1,table2,fig7}  # the kinds of job this lane takes
# a run published complete in $PUBLISHED (its path is runs.csv's first column)
published() {
    [ -n "${PUBLISHED:-}" ] && grep -q "^$1,.*,complete," "$PUBLISHED"
}
while read -r kind env x seed; do
    if [ "$kind" = "${UNTIL:-}" ]; then
        echo "$(date +%T) reached the first $kind job: this lane ends (UNTIL=$UNTIL)"
        exit 0
    fi
    [[ ",$KINDS," == *",$kind,"* ]] || continue
    case $kind in
        table1) exp=table1_navigation; key=method ;;
        table2) exp=table2_mujoco; key=method ;;
        *) exp=fig7_head_init; key=head_init ;;
    esac
    run=$exp/paper/$env/$x/seed$seed  # its path under OUT, as runs.csv names it
    dir=$OUT/$run
    [ -f "$dir/summary.json" ] && continue
    published "$run" && continue
    # The claim is a flock on a file, held while the run runs: the kernel drops it when its
    # holder dies, so a lane killed mid-run leaves no stale claim (its run, if it survives
    # the lane, inherits the descriptor and keeps the claim until it ends).
    exec 7>"$CLAIMS/$kind-$env-$x-$seed.lock"
    if ! flock -n 7; then exec 7>&-; continue; fi  # another lane has it
    if [ -f "$dir/summary.json" ]; then exec 7>&-; continue; fi  # finished meanwhile
    echo "$(date +%T) start $kind $env $x $seed"
    "$PY" launch/train.py -m +experiment=$exp protocol=paper env=$env $key=$x seed=$seed \
        hydra/launcher=local hydra.launcher.n_jobs=1 resume=true progress=false \
        hydra.sweep.dir=$OUT/$exp
    rc=$?
    exec 7>&-  # released: a run that did not finish is claimable again
    echo "$(date +%T) end $kind $env $x $seed rc=$rc"
    [ $rc -eq 75 ] && exit 0  # interrupted (SIGTERM): this lane stops with its run
    [ -f "$ROOT/STOP" ] && exit 0
done < <(jobs)
exit 0  # every job of the list is finished or another lane has it
