# Sourced by launch/campaign.sh and launch/campaign_lanes.sh: the campaign's one home for where
# its code comes from (a clean git worktree at COMMIT, a commit on main) and where its runs go
# (OUT, outside the worktree). Leaves the shell in the worktree with PYTHONPATH set to it.
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
COMMIT=${COMMIT:-$(git -C "$REPO" rev-parse main)}
ROOT=${CAMPAIGN_ROOT:-$(dirname "$REPO")/campaign}
WT=$ROOT/wt-${COMMIT:0:7}
OUT=${OUT:-$ROOT/out}
PY=${PYTHON:-$REPO/.venv/bin/python}
me=$(basename "$0")
git -C "$REPO" merge-base --is-ancestor "$COMMIT" main \
    || { echo "$me: $COMMIT is not on main" >&2; exit 2; }
mkdir -p "$ROOT"
exec 9>"$ROOT/.worktree.lock"
flock 9  # two lanes starting together must not both add the worktree
[ -d "$WT" ] || git -C "$REPO" worktree add --detach "$WT" "$COMMIT" >/dev/null \
    || { echo "$me: cannot add the worktree $WT" >&2; exit 2; }
flock -u 9
if [ -n "$(git -C "$WT" status --porcelain --untracked-files=no)" ]; then
    echo "$me: worktree $WT is not clean" >&2; exit 2
fi
cd "$WT"
export PYTHONPATH=$WT  # this worktree's code, not the editable install's checkout
