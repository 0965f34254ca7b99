"""Keep the tables quoted in analysis/REPORT.md identical to the published ones.

The report quotes a published file between two markers::

    <!-- include tables/table1.md -->
    ...replaced...
    <!-- /include -->

A paper table (``tables/tableN.md``) is quoted as its "Ours:" line, the view with the paper's
value beside ours and its notes; any other file is quoted whole (its title line dropped).
``python -m analysis report`` rewrites the blocks from ``analysis/results``; ``--check`` only
says whether they are in step (a test runs it).
"""

from __future__ import annotations

import re
from pathlib import Path

from analysis.results import PUBLISHED

REPORT = PUBLISHED.parent / "REPORT.md"
_BLOCK = re.compile(r"(<!-- include (?P<name>[^ ]+) -->\n)(?P<body>.*?)(<!-- /include -->)", re.S)


def quote(name: str, results: Path = PUBLISHED) -> str:
    """The text the report shows for the published file ``name`` (relative to ``results``)."""
    path = results / name
    if not path.is_file():
        return f"*{name} has not been published yet (make results).*\n"
    lines = path.read_text().splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    while lines and not lines[0].strip():
        lines = lines[1:]
    if "Beside the paper:" in lines:
        ours = next((x for x in lines if x.startswith("Ours:")), None)
        rest = lines[lines.index("Beside the paper:") + 2 :]
        lines = ([ours, ""] if ours else []) + rest
    return "\n".join(lines).rstrip("\n") + "\n"


def render(text: str, results: Path = PUBLISHED) -> str:
    return _BLOCK.sub(lambda m: m.group(1) + quote(m.group("name"), results) + m.group(4), text)


def main(check: bool = False, report: Path = REPORT, results: Path = PUBLISHED) -> int:
    text = report.read_text()
    new = render(text, results)
    if check:
        if new != text:
            print(
                f"{report} quotes tables that differ from {results}: run python -m analysis report"
            )
            return 1
        print(f"{report}: every quoted table is the published one")
        return 0
    if new != text:
        report.write_text(new)
    print(f"{report}: {len(_BLOCK.findall(text))} quoted file(s) brought up to date")
    return 0
