"""Benchmarks, measured side by side in one process with one torch thread.

    python -m bench                 # navigation: iteration vs. its network-math floor, and
                                    # a HalfCheetah iteration and test vs. independent floors
    python -m bench --mujoco        # the HalfCheetah floors alone (about a minute)
    python -m bench --mujoco --floors hopper halfcheetah ant --floor-repeats 7
    python -m bench --envs navigation_type1 navigation_type3 --repeats 30
    python -m bench --envs hopper halfcheetah ant     # MuJoCo: where an iteration's time goes
    python -m bench --logging       # also the cost of logging a protocol=quick run
    python -m bench --mujoco --floors --aggregate   # the aggregate bootstrap alone
    python -m bench --mujoco --floors --startup     # launch/train.py refusing bad input
    python -m bench --mujoco --floors --figures     # the figures' caption wrapping

Navigation envs are timed by bench.navigation, MuJoCo envs by bench.locomotion (half the
repeats, at least 5), the ``--floors`` envs by bench.mujoco_floors against bench.floors and
``--logging`` by bench.logging_cost, ``--aggregate`` by bench.aggregate, ``--startup`` by
bench.startup, ``--figures`` by bench.figures; a table, or
``--json``.
"""

from __future__ import annotations

import argparse
import json

from bench import navigation
from bench.mujoco_floors import bench_floors, print_floors
from bench.navigation import bench_navigation

LOCOMOTION = ("hopper", "halfcheetah", "ant")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m bench",
        description=f"{__doc__}\n{navigation.__doc__}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--envs",
        nargs="+",
        default=None,
        help="navigation_type1/2/3 and/or hopper halfcheetah ant (default: "
        "navigation_type1, none with --mujoco)",
    )
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument(
        "--floors",
        nargs="*",
        default=["halfcheetah"],
        choices=LOCOMOTION,
        help="MuJoCo envs whose iteration and test are timed against independent "
        "floors (bench.floors); none with an empty list",
    )
    ap.add_argument("--floor-repeats", type=int, default=5)
    ap.add_argument(
        "--mujoco",
        action="store_true",
        help="only the --floors benchmark (no navigation unless --envs names it)",
    )
    ap.add_argument(
        "--logging",
        action="store_true",
        help="also the cost of both sinks for a quick run's records",
    )
    ap.add_argument(
        "--aggregate",
        action="store_true",
        help="also rliable's aggregate bootstrap against the fast statistics the analysis uses",
    )
    ap.add_argument(
        "--startup",
        action="store_true",
        help="also how long launch/train.py takes to refuse bad input, beside torch's import",
    )
    ap.add_argument(
        "--figures",
        action="store_true",
        help="also every figure from the published results, captions wrapped by bisection "
        "against matplotlib's wrap=True",
    )
    ap.add_argument(
        "--quick-wall-s",
        type=float,
        default=None,
        help="a measured protocol=quick run time to relate the logging cost to",
    )
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return ap


def _print_table(
    results: list[dict],
    loco: list[dict],
    floors: list[dict],
    logging_cost: dict | None,
    aggregate: dict | None,
    startup: dict | None = None,
    figures: dict | None = None,
) -> None:
    for r in results:
        print(f"{r['env']} (median of {r['repeats']}, ms per training iteration)")
        for k, v in r["median_ms"].items():
            ratio = "" if k == "floor" else f"  {r['ratio_to_floor'][k]:.2f}x floor"
            if k in r["ratio_to_own_floor"]:
                own = "floor_k2" if k == "dacorl_k1" else "floor_k5"
                ratio += f", {r['ratio_to_own_floor'][k]:.2f}x {own}"
            print(f"  {k:10s} {v:8.2f}{ratio}")
    for r in loco:
        print(
            f"{r['env']}: iteration {r['iteration_ms']:.1f} ms = {r['ratio']:.2f}x its "
            f"unavoidable parts (physics {r['physics_ms']:.1f} + policy {r['policy_ms']:.1f} "
            f"+ PPO update {r['update_ms']:.1f} ms); {r['steps_per_iteration']:.0f} steps; "
            f"us/step: collect {r['collect_us_per_step']:.0f}, physics "
            f"{r['physics_us_per_step']:.0f}, SyncVectorEnv "
            f"{r['sync_vector_env_us_per_step']:.0f}"
        )
    for r in floors:
        print_floors(r)
    if logging_cost:
        c = logging_cost
        print(
            f"logging a quick run's records: both sinks {c['both_sinks_s']:.2f} s (MCAP "
            f"{c['mcap_s']:.2f}, rerun {c['rerun_s']:.2f}) = {c['overhead_pct']:.2f}% of "
            f"{c['quick_run_wall_s']:.0f} s ({c['quick_run_wall_source']})"
        )
    if aggregate:
        from bench.aggregate import print_aggregate

        print_aggregate(aggregate)
    if startup:
        from bench.startup import print_startup

        print_startup(startup)
    if figures:
        from bench.figures import print_figures

        print_figures(figures)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmarks the flags pick and print their figures (a table, or JSON)."""
    ap = _parser()
    args = ap.parse_args(argv)
    if args.envs is None:  # navigation_type1 unless --mujoco
        args.envs = [] if args.mujoco else ["navigation_type1"]
    bad = [e for e in args.envs if not e.startswith("navigation_type") and e not in LOCOMOTION]
    if bad:
        ap.error(f"--envs: unknown {bad}; allowed: navigation_type1/2/3, {', '.join(LOCOMOTION)}")
    results = [bench_navigation(e, args.repeats) for e in args.envs if e.startswith("navig")]
    loco = []
    if any(e in LOCOMOTION for e in args.envs):
        from bench.locomotion import bench_locomotion

        loco = [
            bench_locomotion(e, max(args.repeats // 2, 5)) for e in args.envs if e in LOCOMOTION
        ]
    floors = [bench_floors(e, args.floor_repeats) for e in args.floors]
    logging_cost = None
    if args.logging:
        from bench.logging_cost import bench_logging

        logging_cost = bench_logging(args.quick_wall_s)
    aggregate = None
    if args.aggregate:
        from bench.aggregate import bench_aggregate

        aggregate = bench_aggregate()
    startup = None
    if args.startup:
        from bench.startup import bench_startup

        startup = bench_startup()
    figures = None
    if args.figures:
        from bench.figures import bench_figures

        figures = bench_figures()
    if args.json:
        print(
            json.dumps(
                {
                    "navigation": results,
                    "locomotion": loco,
                    "floors": floors,
                    "logging": logging_cost,
                    "aggregate": aggregate,
                    "startup": startup,
                    "figures": figures,
                },
                indent=2,
            )
        )
        return
    _print_table(results, loco, floors, logging_cost, aggregate, startup, figures)


if __name__ == "__main__":
    main()
