"""A figure's caption is broken into lines once, by bisection, where matplotlib's wrap=True
breaks it in the PNG (docs/speed.md, "Figures")."""

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from analysis.figures.common import CAPTION_FONTSIZE, _wrapped  # noqa: E402

CAPTIONS = Path(__file__).resolve().parents[2] / "analysis" / "results" / "figures" / "captions.md"


def _published_captions() -> list[str]:
    lines = CAPTIONS.read_text().splitlines()
    return [line.split("**: ", 1)[1] for line in lines if line.startswith("- **")]


def _matplotlibs_lines(fig, text: str) -> str:
    """What wrap=True draws at savefig.dpi, where the PNG is drawn."""
    t = fig.text(0.0, -0.01, text, ha="left", va="top", fontsize=CAPTION_FONTSIZE, wrap=True)
    dpi = fig.dpi
    fig.set_dpi(plt.rcParams["savefig.dpi"])
    fig.canvas.draw()
    lines = t._get_wrapped_text()
    fig.set_dpi(dpi)
    t.remove()
    return lines


@pytest.mark.parametrize("figsize", [(9.2, 3.3), (4.6, 3.0)])
def test_captions_break_where_matplotlibs_wrap_breaks_them(figsize):
    captions = _published_captions()
    assert len(captions) >= 8 and max(map(len, captions)) > 500  # long ones: several lines
    fig = plt.figure(figsize=figsize)
    try:
        # and two edge cases: given line breaks stay; a word wider than a line gets its own
        for text in captions + ["one\nparagraph per line of the text", "a-word-wider-" * 30]:
            got = _wrapped(fig, text)
            assert got == _matplotlibs_lines(fig, text)
            assert got.replace("\n", " ") == text.replace("\n", " ")  # no word lost or split
        assert all(_wrapped(fig, text).count("\n") >= 2 for text in captions if len(text) > 700)
        assert fig.dpi == 100  # measured at savefig.dpi, then given back
    finally:
        plt.close(fig)
