"""Regenerating the paper's tables and figures from run directories (SPEC 6).

    python -m analysis tables  --runs outputs --out outputs/paper/tables
    python -m analysis figures --runs outputs --out outputs/paper/figures

``load_runs`` gives the tidy tables (one row per run; long R_ave and training-return tables)
for any other analysis.
"""

from analysis.load import RunSet, load_runs

__all__ = ["RunSet", "load_runs"]
