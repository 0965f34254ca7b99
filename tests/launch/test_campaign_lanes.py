"""launch/campaign_lanes.sh: two lanes share one ordered list of campaign runs; each run is
made exactly once, finished runs are skipped, and an interrupted run ends its lane, claimable
again. The training command is replaced by a fake that only records what it was asked."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LANES = REPO / "launch" / "campaign_lanes.sh"

#: a stand-in for the venv's python: notes the run it was given, writes its summary, and
#: exits with $FAKE_RC_<method or head init> if set (75: interrupted)
FAKE = r"""#!/usr/bin/env bash
for a in "$@"; do case $a in
  env=*) env=${a#env=};; method=*) x=${a#method=};; head_init=*) x=${a#head_init=};;
  seed=*) seed=${a#seed=};; hydra.sweep.dir=*) sweep=${a#hydra.sweep.dir=};;
esac; done
echo "$env $x $seed $PYTHONPATH" >> "$FAKE_LOG"
rc_var=FAKE_RC_$x; rc=${!rc_var:-0}
[ "$rc" = 0 ] && mkdir -p "$sweep/paper/$env/$x/seed$seed" \
  && echo '{}' > "$sweep/paper/$env/$x/seed$seed/summary.json"
exit "$rc"
"""


@pytest.fixture()
def campaign(tmp_path):
    head = subprocess.run(
        ["git", "rev-parse", "main"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.strip()
    fake = tmp_path / "fake_python"
    fake.write_text(FAKE)
    fake.chmod(0o755)
    env = dict(
        os.environ,
        COMMIT=head,
        CAMPAIGN_ROOT=str(tmp_path / "campaign"),
        PYTHON=str(fake),
        FAKE_LOG=str(tmp_path / "calls.log"),
    )
    yield env, tmp_path, head
    subprocess.run(
        ["git", "worktree", "remove", "--force", str(tmp_path / "campaign" / f"wt-{head[:7]}")],
        cwd=REPO,
        capture_output=True,
    )


def _calls(tmp_path: Path) -> list[tuple[str, ...]]:
    log = tmp_path / "calls.log"
    return [tuple(x.split()) for x in log.read_text().splitlines()] if log.exists() else []


def test_two_lanes_make_every_run_once_in_order_from_the_worktree(campaign):
    env, tmp, head = campaign
    done = tmp / "campaign/out/table1_navigation/paper/navigation_type1/naive/seed0"
    done.mkdir(parents=True)
    (done / "summary.json").write_text("{}")  # finished before: never run again
    lanes = [subprocess.Popen(["bash", str(LANES)], env=env) for _ in range(2)]
    assert [p.wait(timeout=120) for p in lanes] == [0, 0]
    calls = _calls(tmp)
    runs = [c[:3] for c in calls]
    assert len(runs) == len(set(runs)) == 123  # 90 + 4 + 30 runs, less the finished one
    assert ("navigation_type1", "naive", "0") not in runs
    assert {c[3] for c in calls} == {str(tmp / "campaign" / f"wt-{head[:7]}")}
    # seeds 0-2 (Type I first) come before HalfCheetah, then seeds 3-4, then Fig. 7 (the lanes
    # interleave, so the log's order may differ from the list's by a run or so)
    fig7 = [i for i, r in enumerate(runs) if r[1] in ("random", "random_head")]
    late = [i for i, r in enumerate(runs) if int(r[2]) >= 3 and i not in fig7]
    type1 = [
        i
        for i, r in enumerate(runs)
        if r[0] == "navigation_type1" and int(r[2]) <= 2 and i not in fig7
    ]
    cheetah = [i for i, r in enumerate(runs) if r[0] == "halfcheetah"]
    assert max(type1) < 20 and min(late) > 54 and min(fig7) > 85 and len(fig7) == 30
    assert len(cheetah) == 4 and 50 < min(cheetah) and max(cheetah) < min(late) + 3


def _claimable(tmp: Path, job: str) -> bool:
    lock = tmp / "campaign" / "claims" / f"{job}.lock"
    return subprocess.run(["flock", "-n", str(lock), "true"]).returncode == 0


def test_an_interrupted_run_ends_its_lane_and_stays_claimable(campaign):
    env, tmp, _ = campaign
    lane = subprocess.run(["bash", str(LANES)], env=dict(env, FAKE_RC_naive="75"), timeout=60)
    assert lane.returncode == 0
    assert [c[:3] for c in _calls(tmp)] == [("navigation_type1", "naive", "0")]
    assert _claimable(tmp, "table1-navigation_type1-naive-0")
    # a failing run is released too, and the lane goes on to the next
    (tmp / "calls.log").unlink()
    (tmp / "campaign" / "STOP").touch()  # one run, then stop
    subprocess.run(["bash", str(LANES)], env=dict(env, FAKE_RC_naive="1"), timeout=60)
    assert [c[:3] for c in _calls(tmp)] == [("navigation_type1", "naive", "0")]
    assert _claimable(tmp, "table1-navigation_type1-naive-0")
    (tmp / "campaign" / "STOP").unlink()
    subprocess.run(["bash", str(LANES)], env=env, timeout=120)
    assert len(_calls(tmp)) == 1 + 124  # the failed run is made again, then every other


def test_a_claim_held_by_a_live_process_is_skipped_and_a_dead_one_leaves_none(campaign):
    """A claim is a flock: a run still going (here a process holding it) keeps its job; a lane
    killed mid-run (SIGKILL, a machine gone) leaves nothing that blocks the job later."""
    env, tmp, _ = campaign
    claims = tmp / "campaign" / "claims"
    claims.mkdir(parents=True)
    held = claims / "table1-navigation_type1-naive-0.lock"
    holder = subprocess.Popen(["flock", str(held), "sleep", "60"])
    dead = claims / "table1-navigation_type1-crlunsup_ewc-0.lock"
    subprocess.run(["flock", str(dead), "true"], check=True)  # held once, by one now gone
    try:
        for _ in range(50):  # until the holder has the lock
            if not _claimable(tmp, "table1-navigation_type1-naive-0"):
                break
        (tmp / "campaign" / "STOP").touch()  # one run, then stop
        subprocess.run(["bash", str(LANES)], env=env, timeout=60)
    finally:
        holder.kill()
    assert [c[:3] for c in _calls(tmp)] == [("navigation_type1", "crlunsup_ewc", "0")]


def test_a_lane_can_take_one_kind_of_job_only(campaign):
    env, tmp, _ = campaign
    subprocess.run(["bash", str(LANES)], env=dict(env, KINDS="table2"), timeout=60, check=True)
    runs = [c[:3] for c in _calls(tmp)]
    assert runs == [("halfcheetah", m, "0") for m in ("dacorl", "oracle", "naive", "llirl")]


def test_a_lane_can_end_where_the_list_reaches_a_kind(campaign):
    """UNTIL=table2: Table I seeds 0-2 and nothing after; the HalfCheetah lanes take over."""
    env, tmp, _ = campaign
    subprocess.run(["bash", str(LANES)], env=dict(env, UNTIL="table2"), timeout=120, check=True)
    runs = [c[:3] for c in _calls(tmp)]
    assert len(runs) == len(set(runs)) == 54 and {int(r[2]) for r in runs} == {0, 1, 2}
    assert {r[1] for r in runs} == {"naive", "crlunsup_ewc", "cdkd", "llirl", "dacorl", "oracle"}
    subprocess.run(["bash", str(LANES)], env=dict(env, KINDS="table2"), timeout=60, check=True)
    assert [c[0] for c in _calls(tmp)[54:]] == ["halfcheetah"] * 4


def test_a_commit_off_main_is_refused_before_any_run(campaign):
    env, tmp, _ = campaign
    r = subprocess.run(
        ["bash", str(LANES)], env=dict(env, COMMIT="0" * 40), capture_output=True, text=True
    )
    assert r.returncode == 2 and "is not on main" in r.stderr and not _calls(tmp)


def test_runs_published_complete_are_skipped_when_asked(campaign):
    """A fresh machine has no out/: PUBLISHED=<runs.csv> skips the runs published complete there
    (and only those: a partial one is made again), and a missing file stops before any run."""
    env, tmp, _ = campaign
    csv = tmp / "runs.csv"
    csv.write_text(
        "path,env,status,commit\n"
        "table1_navigation/paper/navigation_type1/naive/seed0,navigation_type1,complete,abc\n"
        "table1_navigation/paper/navigation_type1/cdkd/seed0,navigation_type1,partial,abc\n"
        "fig7_head_init/quick/navigation_type1/random/seed0,navigation_type1,complete,abc\n"
    )
    subprocess.run(["bash", str(LANES)], env=dict(env, PUBLISHED=str(csv)), timeout=120)
    runs = [c[:3] for c in _calls(tmp)]
    assert len(runs) == 123 and ("navigation_type1", "naive", "0") not in runs
    assert ("navigation_type1", "cdkd", "0") in runs  # partial: made again
    assert ("navigation_type1", "random", "0") in runs  # a quick run is not a paper one
    (tmp / "calls.log").unlink()
    bad = subprocess.run(
        ["bash", str(LANES)],
        env=dict(env, PUBLISHED=str(tmp / "nope.csv")),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "PUBLISHED=" in bad.stderr and not _calls(tmp)
