"""What the platform sets where the paper is silent or differs: ``settings.md``, read from the
configs (``conf/``) and the composed env defaults, beside what the paper says, with the reason.
The report quotes it, so the values it states are the ones the code runs with."""

from __future__ import annotations

from pathlib import Path

import yaml

from analysis.select import Context
from analysis.style import ENV_LABELS, ENVS

CONF = Path(__file__).resolve().parent.parent / "conf"


def _yaml(rel: str) -> dict:
    p = CONF / rel
    return yaml.safe_load(p.read_text()) if p.is_file() else {}


def _per_env(ctx: Context, section: str, key: str) -> str:
    vals = [
        f"{ENV_LABELS[e]} {ctx.defaults[e][section][key]:.3g}"
        for e in ENVS
        if e in ctx.defaults and key in ctx.defaults[e].get(section, {})
    ]
    return ", ".join(vals) or "-"


def settings_markdown(ctx: Context) -> str:
    rows = _run_rows(ctx) + _method_rows()
    out = [
        "# What the platform sets, beside the paper",
        "",
        "Read from `conf/` and the composed env defaults when the tables were made.",
        "",
        "| setting | the paper | ours | why |",
        "|:--|:--|:--|:--|",
    ]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(out) + "\n"


def _run_rows(ctx: Context) -> list[tuple[str, str, str, str]]:
    """(setting, the paper, ours, why): training length, the detector and the tasks."""
    paper, quick = _yaml("protocol/paper.yaml"), _yaml("protocol/quick.yaml")
    return [
        (
            "training per task (`protocol`)",
            "1,000 policy iterations, a test every 100",
            f"`paper`: {paper.get('iterations_per_task')} iterations, a test every "
            f"{paper.get('eval_every')}; `quick`: {quick.get('iterations_per_task')}, every "
            f"{quick.get('eval_every')}",
            "quick runs fit this machine; they give shapes, and only `paper` runs give verdicts",
        ),
        (
            "CRP likelihood scale `context.sigma`",
            "not given",
            _per_env(ctx, "context", "sigma"),
            "chosen blind on the selection sequence (tasks.seed=1) by a rule that reads neither "
            "the labels nor their number (docs/hyperparameters.md)",
        ),
        (
            "CRP concentration `context.alpha`",
            "tuned per env to give the K_T it reports",
            _per_env(ctx, "context", "alpha"),
            "chosen with sigma by the same blind rule",
        ),
        (
            "cluster spread `tasks.cluster_std`",
            "not given",
            _per_env(ctx, "tasks", "cluster_std") + " (fraction of each parameter's range)",
            "an environment choice (SPEC 1.1): visibly separate clusters",
        ),
    ]


def _method_rows() -> list[tuple[str, str, str, str]]:
    """(setting, the paper, ours, why): the methods' own settings."""
    dac, cdkd = _yaml("method/dacorl.yaml"), _yaml("method/cdkd.yaml")
    crl, llirl = _yaml("method/crlunsup_ewc.yaml"), _yaml("method/llirl.yaml")
    fam = crl.get("per_family", {})
    return [
        (
            "distillation weight `method.kd_lambda`",
            "a value in [0, 1], not given",
            f"DaCoRL {dac.get('kd_lambda')}, CDKD {cdkd.get('kd_lambda')}",
            "the best mean R̄_ave of DaCoRL on the selection sequence over a grid reaching small "
            "values, fixed before its runs (docs/hyperparameters.md)",
        ),
        (
            "heads distilled (Eq. 13)",
            "every head, the trained one included",
            "every head" if dac.get("distill_current_head") else "all but the trained one",
            "as Eq. 13",
        ),
        (
            "CRL-Unsup threshold / `lambda_ewc`",
            "in the original's reward units",
            "; ".join(f"{k} {v.get('threshold')} / {v.get('lambda_ewc')}" for k, v in fam.items()),
            "blind rules on the selection sequence (docs/crlunsup.md)",
        ),
        (
            "CDKD's number of contexts K",
            "the number DaCoRL detects",
            str(cdkd.get("num_contexts")),
            "auto: DaCoRL's detector on the same sequence",
        ),
        (
            "LLIRL's CRP concentration / likelihood",
            "LLIRL's code",
            f"{llirl.get('concentration')} / {llirl.get('variant')}",
            "docs/llirl.md",
        ),
    ]


def write_settings(ctx: Context, out: Path) -> list[Path]:
    p = out / "settings.md"
    p.write_text(settings_markdown(ctx))
    return [p]
