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
    text = textwrap.fill(footer or FOOTER_FALLBACK, width=int(fig.get_figwidth() * 16),  # 7 pt: ~16 chars/in
                         break_on_hyphens=False)  # a run id (tgr-3b1da70046) stays on one line
    frac = min(0.3, FOOTER_HEIGHT_IN * (text.count("\n") + 1) / height)
    engine = fig.get_layout_engine()
    if engine is not None and hasattr(engine, "set"):
        engine.set(rect=(0, frac, 1, 1 - frac))
    fig.text(0.995, frac * 0.3 / (text.count("\n") + 1), text, ha="right", va="bottom",
             fontsize=7, color="0.35")


def palette(n: int) -> list:
    """n distinct colours: the colour-blind palette up to its 10, tab20 past it (a palette repeats past its size)."""
    return sns.color_palette("colorblind" if n <= 10 else "tab20", max(n, 1))


def recipe_order(labels) -> list:
    """The recipes of a training figure in drawing order: alphabetical, ours (TGR) last, so it is drawn on top."""
    return sorted(dict.fromkeys(labels), key=lambda r: (str(r).startswith("TGR"), str(r)))


def recipe_colors(labels) -> dict:
    """label -> colour by recipe_order, so the return and targeting figures give one recipe one colour (a targeting
    label is its recipe's name and a seed count, which sorts as the name alone does)."""
    ordered = recipe_order(labels)
    return dict(zip(ordered, palette(len(ordered))))


LEGEND_ROW_IN = 0.16  # the height of one legend row at 7 pt


def axes_above_legend(fig: Figure, plot_height: float, entries: int, columns: int = 1, panels: int = 1):
    """`panels` axes side by side over a row kept for a legend of `entries` lines (legend_below fills it), so the
    legend covers no data and stays clear of the footer. Returns (the axes, the legend's axes)."""
    rows = -(-entries // columns) + 1
    grid = fig.add_gridspec(2, panels, height_ratios=[plot_height, LEGEND_ROW_IN * rows])
    axes = [fig.add_subplot(grid[0, i]) for i in range(panels)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    legend_ax = fig.add_subplot(grid[1, :])
    legend_ax.axis("off")
    return axes, legend_ax


def legend_below(legend_ax, ax, columns: int = 1) -> None:
    """The legend of `ax` drawn in the row axes_above_legend kept for it."""
    handles, labels = ax.get_legend_handles_labels()
    legend_ax.legend(handles, labels, loc="upper center", ncols=columns, fontsize=7, frameon=False,
                     borderaxespad=0.0)


def legend_width(labels, at_least: float) -> float:
    """Inches a figure needs for a one-column legend of `labels` at 7 pt (about 0.055 in a character), or at_least."""
    return max(at_least, 0.055 * max((len(str(label)) for label in labels), default=0) + 1.0)


def legend_height(entries: int, columns: int = 1) -> float:
    """Inches a figure grows by for the legend row of axes_above_legend."""
    return LEGEND_ROW_IN * (-(-entries // columns) + 1)


def save_figure(fig: Figure, out_dir: Path | str, stem: str, dpi: int) -> Written:
    """Writes `stem`.png and `stem`.pdf into out_dir; returns both paths with the Figure."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.pdf"]
    fig.savefig(paths[0], dpi=dpi)
    fig.savefig(paths[1])
    return Written(paths, figure=fig)


