"""Figures from train runs: return curves per architecture (paper Fig. mean_return_plot) and Table I."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import seaborn as sns

from isli.report.plots.common import Written, new_figure, save_figure, style
from isli.report.frames import bootstrap_mean_ci, final_returns, markdown_table

ARCH_LABELS = {"ds": "DS", "gat_ds": "GAT+DS", "gat_ds_rn": "GAT+(DS+RN)", "tgr": "TGR (ours)"}
HPARAMS = {"ppo.clip_eps": "clip", "ppo.ent_coef": "entropy", "model.d_model": "d_model",
           "model.n_layers": "n_layers"}


def _seed_units(metrics: pd.DataFrame) -> pd.Series:
    """One label per independent seed: (run_id, seed), since a run may vmap several seeds."""
    run = metrics["run_id"].astype(str) if "run_id" in metrics else ""
    return run + "/" + metrics["seed"].astype(str)


def fig_return_curves(metrics: pd.DataFrame, out_dir: Path | str, *, footer: str | None = None,
                      source: str = "sweep arch_comparison", dpi: int = 150,
                      n_boot: int = 1000) -> Written:
    """Mean episode return vs env steps per architecture, with a 95% bootstrap CI band across seeds.

    metrics: one row per (run, seed, update) with arch, seed, update, env_steps, episode_return
    (run_id optional). Curves are aligned on `update`; x is the mean env_steps at that update.
    """
    df = metrics.dropna(subset=["episode_return"]).assign(unit=_seed_units)
    archs = sorted(df["arch"].unique(), key=lambda a: (a == "tgr", str(a)))  # ours last, on top
    colors = dict(zip(archs, sns.color_palette("colorblind", len(archs))))
    seeds = {a: df.loc[df["arch"] == a, "unit"].nunique() for a in archs}
    with style():
        fig = new_figure(6.4, 4.2, footer)
        ax = fig.add_subplot()
        for arch in archs:
            d = df[df["arch"] == arch]
            wide = d.pivot_table(index="update", columns="unit", values="episode_return", aggfunc="mean")
            x = d.groupby("update")["env_steps"].mean().reindex(wide.index).to_numpy()
            mean = wide.mean(axis=1).to_numpy()
            label = f"{ARCH_LABELS.get(arch, arch)} (n={seeds[arch]})"
            ax.plot(x, mean, color=colors[arch], lw=1.8, label=label)
            if seeds[arch] > 1:
                lo, hi = bootstrap_mean_ci(wide.to_numpy(), n_boot=n_boot)
                ax.fill_between(x, lo, hi, color=colors[arch], alpha=0.25, lw=0)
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


def _status_summary(statuses: pd.Series) -> str:
    counts = Counter(statuses.fillna("?"))
    if len(counts) == 1:
        return next(iter(counts))
    return ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))


def fig_grid_search_table(runs: pd.DataFrame, metrics: pd.DataFrame, out_dir: Path | str, *,
                          footer: str | None = None, dpi: int = 150) -> Written:
    """Table I with results: final return mean ± s.d. over seeds per (clip, entropy, d_model, n_layers).

    runs: index rows of the grid-search train runs (run_id, status, the swept columns).
    metrics: their metrics.parquet rows, with run_id. Writes grid_search.md and grid_search.csv.
    """
    runs = runs.copy()
    for col in HPARAMS:
        if col not in runs:
            runs[col] = np.nan
    empty = pd.DataFrame(columns=["run_id", "seed", "final_return", "env_steps"])
    final = final_returns(metrics) if len(metrics) else empty
    joined = runs[["run_id", "status", *HPARAMS]].merge(final, on="run_id", how="left")
    table = (joined.groupby(list(HPARAMS), dropna=False, sort=False)
             .agg(final_return_mean=("final_return", "mean"), final_return_sd=("final_return", "std"),
                  seeds=("final_return", "count"), env_steps=("env_steps", "max"),
                  runs=("run_id", lambda r: " ".join(sorted(set(map(str, r))))))
             .reset_index())
    status = runs.groupby(list(HPARAMS), dropna=False, sort=False)["status"].agg(_status_summary)
    table = table.merge(status.rename("status").reset_index(), on=list(HPARAMS), how="left")
    table = table.rename(columns=HPARAMS).sort_values("final_return_mean", ascending=False,
                                                      na_position="last").reset_index(drop=True)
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


def fig_targeting_curves(metrics: pd.DataFrame, out_dir: Path | str, *, footer: str | None = None,
                         dpi: int = 150, window: int = 20) -> Written:
    """Does the prober learn to target the leader? Per run: the leader's share of its interactions and
    the estimator-free accuracy (the most-touched agent is the leader), over the episodes that ended in
    each update, averaged over the episodes of `window` updates, beside chance 1/N.

    metrics: one row per (run, seed, update) with run_id, label, num_agents, env_steps, leader_share,
    argmax_correct, episodes_done.
    """
    df = metrics[metrics["episodes_done"] > 0]
    with style():
        fig = new_figure(8.4, 4.0, footer)
        axes = fig.subplots(1, 2, sharex=True)
        colors = sns.color_palette("colorblind", max(df["label"].nunique(), 1))
        for color, (label, d) in zip(colors, df.groupby("label", sort=False)):
            d = d.groupby("update").mean(numeric_only=True)
            n = d["episodes_done"].rolling(window, min_periods=1).sum()
            for ax, col in zip(axes, ("leader_share", "argmax_correct")):
                # weighted by the episodes behind each update's mean: an update where one episode ended counts once
                mean = (d[col] * d["episodes_done"]).rolling(window, min_periods=1).sum() / n
                ax.plot(d["env_steps"], mean, color=color, lw=1.5, label=label)
        chance = 1.0 / float(df["num_agents"].iloc[0]) if len(df) else np.nan
        for ax, title in zip(axes, ("leader's share of interactions", "most-touched agent is the leader")):
            ax.axhline(chance, color="0.4", ls=":", lw=1, label=f"chance 1/N = {chance:.3f}")
            ax.set_xlabel("environment steps")
            ax.set_title(title, fontsize=9)
        axes[0].set_ylabel(f"per episode (mean over {window} updates)")
        axes[1].legend(fontsize=6, loc="center right")
    return save_figure(fig, out_dir, "targeting_curves", dpi)
