"""Figures from train runs: return curves per architecture (paper Fig. mean_return_plot) and Table I."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pandas as pd

from isli.report.plots.common import (Written, axes_above_legend, legend_below, legend_height, legend_width, new_figure,
                                      recipe_colors, recipe_order, save_figure, style)
from isli.report.frames import markdown_table
from isli.report.recipes import ARCH_LABELS


def fig_return_curves(bands: pd.DataFrame, out_dir: Path | str, *, footer: str | None = None,
                      source: str = "sweep arch_comparison", window: int = 1, left_out=(), dpi: int = 150) -> Written:
    """Mean episode return vs env steps, one curve per recipe (in a sweep of encoders: per encoder), with a 95%
    bootstrap CI band across its seeds.

    bands: isli.report.figure_tables.return_bands (recipe, arch, env_steps, mean, lo, hi, seeds); left_out: the runs
    not drawn because they have not completed, named in the title.
    """
    recipes = recipe_order(bands["recipe"].unique())
    colors = recipe_colors(recipes)
    seeds = {r: int(bands.loc[bands["recipe"] == r, "seeds"].iloc[0]) for r in recipes}
    archs = sorted({ARCH_LABELS.get(a, a) for a in bands["arch"]})
    with style():
        fig = new_figure(legend_width([f"{r} (n={seeds[r]})" for r in recipes], 8.0), 4.0 + legend_height(len(recipes)),
                         footer)
        (ax,), legend_ax = axes_above_legend(fig, 4.0, len(recipes))
        for recipe in recipes:
            d = bands[bands["recipe"] == recipe]
            ax.plot(d["env_steps"], d["mean"], color=colors[recipe], lw=1.5, label=f"{recipe} (n={seeds[recipe]})")
            if seeds[recipe] > 1:
                ax.fill_between(d["env_steps"], d["lo"], d["hi"], color=colors[recipe], alpha=0.25, lw=0)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("episode return" + (f" (mean over {window} updates)" if window > 1 else ""))
        legend_below(legend_ax, ax)
        counts = sorted(set(seeds.values()))
        band = "band: 95% bootstrap CI of the mean over seeds" if max(counts) > 1 else "single seeds: no band"
        what = "per encoder" if source.startswith(("sweep", "encoder")) else f"per recipe, {', '.join(archs)} · {source}"
        omitted = f" · not completed, left out: {', '.join(left_out)}" if left_out else ""
        ax.set_title(textwrap.fill(f"Mean return {what} · n: seeds · {band}{omitted}", 100), fontsize=8)
    return save_figure(fig, out_dir, "return_curves", dpi)


def fig_grid_search_table(table: pd.DataFrame, out_dir: Path | str, *,
                          footer: str | None = None, dpi: int = 150) -> Written:
    """Table I with results (isli.report.figure_tables.grid_search_results): writes grid_search.md and .csv."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv, md = out / "grid_search.csv", out / "grid_search.md"
    table.to_csv(csv, index=False)
    md.write_text(_grid_markdown(table, footer))
    return Written([md, csv], table=table)


def _grid_markdown(table: pd.DataFrame, footer: str | None) -> str:
    """Table I as markdown: the best finite row in bold, missing returns as a dash."""
    def fmt(row) -> str:
        if pd.isna(row.final_return_mean):
            return "—"
        sd = "" if pd.isna(row.final_return_sd) else f" ± {row.final_return_sd:.2f}"
        return f"{row.final_return_mean:.2f}{sd}"

    def num(v) -> str:
        return "?" if pd.isna(v) else f"{v:g}"

    shown = pd.DataFrame({
        "PPO clip": table["clip"].map(num), "entropy coef.": table["entropy"].map(num),
        "S5 d_model": table["d_model"].map(num), "S5 layers": table["n_layers"].map(num),
        "final return (mean ± s.d. over seeds)": [fmt(r) for r in table.itertuples()],
        "seeds": table["seeds"], "env steps": table["env_steps"].map(num), "status": table["status"],
    }).astype(str)
    if table["final_return_mean"].notna().any():
        shown.iloc[0] = [f"**{v}**" for v in shown.iloc[0]]
    return ("# Table I: grid search with results\n\n"
            "Final return: the last logged `episode_return` of each seed, mean ± s.d. across seeds; "
            "rows sorted best first, best in bold.\n\n"
            f"{markdown_table(shown)}\n\n_{footer or 'preset ?'}_\n")


def fig_targeting_curves(curves: pd.DataFrame, out_dir: Path | str, *, chance: float, window: int,
                         footer: str | None = None, dpi: int = 150) -> Written:
    """Does the prober learn to target the leader? Per recipe, its seeds pooled: the leader's share of its
    interactions and the estimator-free accuracy (the most-touched agent is the leader) beside chance 1/N.

    curves: isli.report.figure_tables.targeting_curves (label, env_steps, leader_share, argmax_correct).
    """
    labels = list(dict.fromkeys(curves["label"]))
    with style():
        fig = new_figure(legend_width(labels, 8.4), 3.6 + legend_height(len(labels) + 1), footer)
        axes, legend_ax = axes_above_legend(fig, 3.6, len(labels) + 1, panels=2)
        colors = recipe_colors(labels)
        for label in labels:
            color, d = colors[label], curves[curves["label"] == label]
            for ax, col in zip(axes, ("leader_share", "argmax_correct")):
                ax.plot(d["env_steps"], d[col], color=color, lw=1.5, label=label)
        for ax, title in zip(axes, ("leader's share of interactions", "most-touched agent is the leader")):
            ax.axhline(chance, color="0.4", ls=":", lw=1, label=f"chance 1/N = {chance:.3f}")
            ax.set_xlabel("environment steps")
            ax.set_title(title, fontsize=9)
        axes[0].set_ylabel(f"per episode (mean over {window} updates)")
        legend_below(legend_ax, axes[1])
    return save_figure(fig, out_dir, "targeting_curves", dpi)
