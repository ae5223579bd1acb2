"""Shared plumbing for the figures: figure creation, style, saving, and the statistics they print.

Figures are built on `matplotlib.figure.Figure` with an Agg canvas, never through pyplot, so no
global figure state leaks between figures or tests and no display is needed.
"""
from __future__ import annotations

import contextlib
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import seaborn as sns
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

FOOTER_FALLBACK = "preset ?"
FOOTER_HEIGHT_IN = 0.25  # room kept at the bottom of every figure for the provenance footer


class Written(list):
    """The paths a figure function wrote (a plain `list[Path]`), with what it drew attached.

    `figure` is the matplotlib Figure (None for tables); `table` is the summary DataFrame, if any.
    """

    def __init__(self, paths=(), figure: Figure | None = None, table: pd.DataFrame | None = None):
        super().__init__(Path(p) for p in paths)
        self.figure = figure
        self.table = table


@contextlib.contextmanager
def style() -> Iterator[None]:
    """The house style for every figure, scoped so it never changes global rcParams."""
    with sns.axes_style("whitegrid"), sns.plotting_context("paper", font_scale=1.1):
        yield


def new_figure(width: float, height: float, footer: str | None, layout: str | None = "constrained") -> Figure:
    """A Figure (constrained layout by default) on an Agg canvas, with the provenance footer at the bottom."""
    fig = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(fig)
    add_footer(fig, footer, height)
    return fig


def add_footer(fig: Figure, footer: str | None, height: float) -> None:
    """Writes the footer (preset · machine · runs) bottom right and keeps the layout clear of it."""
    text = textwrap.fill(footer or FOOTER_FALLBACK, width=int(fig.get_figwidth() * 16))  # 7 pt: ~16 chars/in
    frac = min(0.3, FOOTER_HEIGHT_IN * (text.count("\n") + 1) / height)
    engine = fig.get_layout_engine()
    if engine is not None and hasattr(engine, "set"):
        engine.set(rect=(0, frac, 1, 1 - frac))
    fig.text(0.995, frac * 0.3 / (text.count("\n") + 1), text, ha="right", va="bottom",
             fontsize=7, color="0.35")


def save_figure(fig: Figure, out_dir: Path | str, stem: str, dpi: int) -> Written:
    """Writes `stem`.png and `stem`.pdf into out_dir; returns both paths with the Figure."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.pdf"]
    fig.savefig(paths[0], dpi=dpi)
    fig.savefig(paths[1])
    return Written(paths, figure=fig)


