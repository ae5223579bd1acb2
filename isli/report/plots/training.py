"""Figures from train runs: return curves per architecture (paper Fig. mean_return_plot) and Table I."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import seaborn as sns

from isli.report.plots.common import Written, new_figure, save_figure, style
from isli.report.frames import markdown_table

ARCH_LABELS = {"ds": "DS", "gat_ds": "GAT+DS", "gat_ds_rn": "GAT+(DS+RN)", "tgr": "TGR (ours)"}


def fig_return_curves(bands: pd.DataFrame, out_dir: Path | str, *, footer: str | None = None,
                      source: str = "sweep arch_comparison", dpi: int = 150) -> Written:
    """Mean episode return vs env steps per architecture, with a 95% bootstrap CI band across seeds.

    bands: isli.report.figure_tables.return_bands (arch, env_steps, mean, lo, hi, seeds).
    """
    archs = sorted(bands["arch"].unique(), key=lambda a: (a == "tgr", str(a)))  # ours last, on top
    colors = dict(zip(archs, sns.color_palette("colorblind", len(archs))))
    seeds = {a: int(bands.loc[bands["arch"] == a, "seeds"].iloc[0]) for a in archs}
    with style():
        fig = new_figure(6.4, 4.2, footer)
        ax = fig.add_subplot()
        for arch in archs:
            d = bands[bands["arch"] == arch]
            label = f"{ARCH_LABELS.get(arch, arch)} (n={seeds[arch]})"
            ax.plot(d["env_steps"], d["mean"], color=colors[arch], lw=1.8, label=label)
            if seeds[arch] > 1:
                ax.fill_between(d["env_steps"], d["lo"], d["hi"], color=colors[arch], alpha=0.25, lw=0)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("episode return")
        ax.legend(title="encoder", loc="best")
        counts = sorted(set(seeds.values()))
        n_txt = f"{counts[0]} seeds each" if len(counts) == 1 else (
            "seeds: " + ", ".join(f"{ARCH_LABELS.get(a, a)} {seeds[a]}" for a in archs))
        band = "band: 95% bootstrap CI of the mean" if max(counts) > 1 else "single seed: no band"
        ax.set_title(f"Mean return per graph encoder, {n_txt}\n"
                     f"{source}; line: mean over seeds; {band}", fontsize=8)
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
    """Does the prober learn to target the leader? Per run: the leader's share of its interactions and the
    estimator-free accuracy (the most-touched agent is the leader) beside chance 1/N.

    curves: isli.report.figure_tables.targeting_curves (label, env_steps, leader_share, argmax_correct).
    """
    with style():
        fig = new_figure(8.4, 4.0, footer)
        axes = fig.subplots(1, 2, sharex=True)
        labels = list(dict.fromkeys(curves["label"]))
        colors = sns.color_palette("colorblind", max(len(labels), 1))
        for color, label in zip(colors, labels):
            d = curves[curves["label"] == label]
            for ax, col in zip(axes, ("leader_share", "argmax_correct")):
                ax.plot(d["env_steps"], d[col], color=color, lw=1.5, label=label)
        for ax, title in zip(axes, ("leader's share of interactions", "most-touched agent is the leader")):
            ax.axhline(chance, color="0.4", ls=":", lw=1, label=f"chance 1/N = {chance:.3f}")
            ax.set_xlabel("environment steps")
            ax.set_title(title, fontsize=9)
        axes[0].set_ylabel(f"per episode (mean over {window} updates)")
        axes[1].legend(fontsize=6, loc="center right")
    return save_figure(fig, out_dir, "targeting_curves", dpi)
