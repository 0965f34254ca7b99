"""Command line: ``python -m analysis tables|figures|alphas|sigmas|export [--runs DIR]
[--out DIR]``, ``python -m analysis status SWEEP_DIR``, ``python -m analysis report [--check]``,
``python -m analysis compare RUNS [-o FILE] [--spawn]``, ``python -m analysis features
[--envs ...] [--out DIR] [--cache DIR]`` (the blind choice of ``context.features``),
``python -m analysis shifts [DIR] [--protocol P]`` (where CRL-Unsup's detector fires),
``python -m analysis campaign [DIR] [--merge DOC]`` (the campaign's per-run status table),
``python -m analysis reward-scale`` (navigation returns under plain and squared distance)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from analysis.cli_runs import DEFAULT_RUNS, _context, _report
from analysis.detection import choose_alpha
from analysis.load import load_runs
from analysis.results import PUBLISHED, export, is_results_dir
from analysis.style import ENVS, K_VALUES, NAVIGATION, TABLE3_EXPERIMENT

DEFAULT_OUT = {
    "tables": "outputs/paper/tables",
    "figures": "outputs/paper/figures",
    "alphas": "outputs/paper/tables",
    "sigmas": str(PUBLISHED),
    "export": str(PUBLISHED),
}


def _other_command(argv: list[str]) -> int | None:
    """``report``, ``lambdas`` and ``status``, which take their own arguments; None for the
    others."""
    if argv[:1] == ["compare"]:  # python -m analysis compare RUNS... [-o compare.rrd] [--spawn]
        from analysis.compare import main as compare_main

        return compare_main(argv[1:])
    if argv[:1] == ["report"]:  # python -m analysis report [--check]
        from analysis.report import main as report_main

        ap_r = argparse.ArgumentParser(
            prog="python -m analysis report",
            description="bring the tables quoted in "
            "analysis/REPORT.md up to date with analysis/results",
        )
        ap_r.add_argument("--check", action="store_true", help="only check; exit 1 if stale")
        return report_main(check=ap_r.parse_args(argv[1:]).check)
    if argv[:1] == ["lambdas"]:  # python -m analysis lambdas RUNS_DIR: the kd_lambda rule
        from analysis.sensitivity import kd_lambda_rule

        ap_l = argparse.ArgumentParser(prog="python -m analysis lambdas")
        ap_l.add_argument("runs", help="the select_kd_lambda sweep directory")
        text, _ = kd_lambda_rule(load_runs(ap_l.parse_args(argv[1:]).runs).runs)
        print(text, end="")
        return 0
    if argv[:1] == ["campaign"]:  # python -m analysis campaign [DIR]: per-run status
        from analysis.campaign import main as campaign_main

        return campaign_main(argv[1:])
    if argv[:1] == ["shifts"]:  # python -m analysis shifts [DIR]: CRL-Unsup's detections
        from analysis.shifts import main as shifts_main

        return shifts_main(argv[1:])
    if argv[:1] == ["reward-scale"]:  # python -m analysis reward-scale: plain vs squared
        from analysis.reward_scale import main as reward_scale_main

        return reward_scale_main(argv[1:])
    if argv[:1] == ["features"]:  # python -m analysis features: context.features, blind
        from analysis.feature_options import main as features_main

        return features_main(argv[1:])
    if argv[:1] == ["status"]:  # python -m analysis status SWEEP_DIR
        from analysis.status import main as status_main

        if len(argv) != 2:
            ap_s = argparse.ArgumentParser(prog="python -m analysis status")
            ap_s.add_argument("sweep_dir")
            ap_s.parse_args(argv[1:])
        return status_main(argv[1])
    return None


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m analysis", description=__doc__)
    ap.add_argument(
        "command",
        choices=("tables", "figures", "alphas", "sigmas", "export"),
        help="tables: Tables I-VIII (md, tex, csv) and runs.csv; figures: "
        "Figs. 3-10 (pdf, png); alphas: the alpha per K_T for the Table III "
        "sweeps (conf/experiment/table3_contexts_type*.yaml); sigmas: the "
        "blind rule that chooses each env's context.sigma and context.alpha "
        "on tasks.seed=1, checked on tasks.seed 1, 0, 2 "
        "(sigma_selection.{md,json}; docs/hyperparameters.md); export: the "
        "compact results of the finished runs (default --out "
        "analysis/results)",
    )
    ap.add_argument(
        "--runs",
        default=None,
        help="tree of run directories, or a results "
        "directory (default: outputs, or the committed analysis/results when "
        "outputs holds no runs)",
    )
    ap.add_argument(
        "--out",
        default=None,
        help="output directory (default: outputs/paper/tables or outputs/paper/figures)",
    )
    ap.add_argument(
        "--protocol",
        default=None,
        help="use runs of this protocol only "
        "(default: per table the most faithful one present: paper, quick, smoke)",
    )
    ap.add_argument("--cache", default=None, help="cache directory (default: <out>/.cache)")
    ap.add_argument("--no-cache", action="store_true", help="parse everything afresh")
    ap.add_argument(
        "--include-partial",
        action="store_true",
        help="export: also runs that have not finished (flagged in the tables)",
    )
    ap.add_argument(
        "--replace",
        action="store_true",
        help="export: replace published finished runs that a run of --runs repeats (same "
        "path) with other results (another commit or R_bar_ave); without it they are kept",
    )
    return ap


def _alphas(args, out: Path) -> int:
    """Per K_T: among the alphas of the log grid giving it on the most learning seeds, the
    one nearest the log-middle of seed 0's range (analysis.detection.choose_alpha)."""
    _, ctx = _context(args, out, need_runs=False)
    for env in NAVIGATION:
        iv = ctx.intervals.get(env, {})
        alphas = [choose_alpha(iv, k) for k in K_VALUES]
        for k, a in zip(K_VALUES, alphas, strict=True):
            if a is None:
                print(f"  {env} K_T={k}: no alpha on the grid gives it on any seed")
                continue
            hits = [
                s
                for s, v in sorted(iv.items(), key=lambda x: int(x[0]))
                if str(k) in v and v[str(k)][0] <= a <= v[str(k)][1]
            ]
            r0 = iv.get("0", {}).get(str(k))
            r0 = "-" if r0 is None else f"[{r0[0]:g}, {r0[1]:g}]"
            print(
                f"  {env} K_T={k}: alpha {a:g} (K_T={k} on seeds {','.join(hits)}; "
                f"seed 0 range {r0})"
            )
        ks = [k for k, a in zip(K_VALUES, alphas, strict=True) if a is not None]
        vals = ",".join(f"{a:g}" for a in alphas if a is not None)
        print(f"{TABLE3_EXPERIMENT[env]}: K_T {ks} -> context.alpha: {vals}")
    return 0


def _sigmas(args, out: Path, t0: float) -> int:
    from analysis.detection import compose_env_defaults
    from analysis.select import blind_selection, blind_selection_markdown

    cache = None if args.no_cache else Path(args.cache or out / ".cache")
    rows = blind_selection(compose_env_defaults(list(ENVS)), cache_dir=cache)
    (out / "sigma_selection.json").write_text(json.dumps(rows, indent=1) + "\n")
    md = "# Choosing context.sigma and context.alpha blind\n\n" + blind_selection_markdown(rows)
    (out / "sigma_selection.md").write_text(md)
    print(md)
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


def _export(args, out: Path, ap: argparse.ArgumentParser) -> int:
    runs = Path(args.runs or DEFAULT_RUNS)
    if not runs.exists() or is_results_dir(runs):
        ap.error(f"--runs: {runs} is not a tree of run directories")
    cache = None if args.no_cache else Path(args.cache or runs / ".cache")
    rs = load_runs(runs, cache_dir=cache, exclude=[out])
    ex = export(rs, out, include_partial=args.include_partial, replace=args.replace)
    for path, why in ex.refused:  # one line each: never published, never silently
        print(f"refused: {runs / path}: {why}", file=sys.stderr)
    for path, why in rs.broken:
        print(f"skipped: {runs / path}: {why}", file=sys.stderr)
    print(
        f"{ex.added} run(s) from {runs} exported to {out}"
        + (f", {ex.kept} already there kept" if ex.kept else "")
        + (
            f"; {ex.partial} partial run(s) left out (--include-partial keeps them)"
            if ex.partial
            else ""
        )
        + (f"; {len(ex.refused)} refused (reasons above)" if ex.refused else "")
        + (
            f"; {len(rs.unreadable)} run(s) just started, with nothing recorded yet, skipped"
            if rs.unreadable
            else ""
        )
        + (f"; {len(rs.broken)} run(s) that cannot be read skipped" if rs.broken else "")
    )
    return 0


def _tables_or_figures(args, out: Path, t0: float) -> int:
    from analysis.tables import partial_commands

    rs, ctx = _context(args, out)
    if args.command == "tables":
        from analysis.tables import write_tables

        written = write_tables(ctx, out)
        if rs is not None:
            (out / "runs.csv").write_text(rs.runs.to_csv(index=False, float_format="%.6g"))
    else:
        from analysis.figures import write_figures

        if rs is None:
            from analysis.load import RunSet

            rs = RunSet(Path(args.runs_used), [], [], ctx.runs)
        written = write_figures(ctx, rs, out)
    extra = partial_commands(ctx)
    n = 0 if rs is None else len(rs.runs)
    print(
        f"{len(written)} files in {out} from {n} run(s) under {args.runs_used} "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    _report(rs, ctx, out, extra)
    return 0


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    done = _other_command(argv)
    if done is not None:
        return done
    ap = _parser()
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out or DEFAULT_OUT[args.command])
    out.mkdir(parents=True, exist_ok=True)
    if args.command == "alphas":
        return _alphas(args, out)
    if args.command == "sigmas":
        return _sigmas(args, out, t0)
    if args.command == "export":
        return _export(args, out, ap)
    return _tables_or_figures(args, out, t0)


if __name__ == "__main__":
    sys.exit(main())
