"""Figures from eval runs: generalization surface, confidence histograms, reliability, baselines."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import seaborn as sns

from isli.probers.names import PROBERS
from isli.report.plots.common import Written, new_figure, save_figure, style

PROBER_ORDER = list(PROBERS)
SETTING_ORDER = ["isli", "isli_strong_leader", "obs_noise", "sensing_radius"]


def fig_generalization_surface(mean_return: pd.DataFrame, accuracy: pd.DataFrame, out_dir: Path | str, *,
                               training_point: tuple[int, float] | None, seeds: int, episodes: int,
                               footer: str | None = None, dpi: int = 150) -> Written:
    """Return over N x v_max as a 3D surface and a heatmap, plus the accuracy heatmap; mean over seeds.

    mean_return, accuracy: v_max x N tables (isli.report.figure_tables.surface_grid). The training point
    is a blue dot, as in paper Fig. speed_num_agents.
    """
    ret, acc = mean_return, accuracy
    ns, vs = list(ret.columns), list(ret.index)
    with style():
        fig = new_figure(15.0, 4.8, footer)
        cells = fig.add_gridspec(1, 3, width_ratios=[1.15, 1, 1])
        ax3 = fig.add_subplot(cells[0], projection="3d")
        ax_r = fig.add_subplot(cells[1])
        ax_a = fig.add_subplot(cells[2])
        nn, vv = np.meshgrid(ns, vs)
        z = np.ma.masked_invalid(ret.to_numpy(dtype=float))
        if len(ns) > 1 and len(vs) > 1:
            ax3.plot_surface(nn, vv, z, cmap="viridis", edgecolor="0.3", linewidth=0.2, alpha=0.9)
        else:  # a surface needs two values on both axes; show the points instead
            ax3.scatter(nn.ravel(), vv.ravel(), z.ravel(), c=z.ravel(), cmap="viridis")
        ax3.set(xlabel="N (agents)", ylabel="$v_{max}$ (m/s)", title="mean return")
        ax3.set_zlabel("mean return", labelpad=2)
        ax3.set_box_aspect(None, zoom=0.85)
        annot = ret.size <= 150
        for ax, table, label, fmt, kw in (
                (ax_r, ret, "mean return", ".0f", {"cmap": "viridis"}),
                (ax_a, acc, "accuracy", ".0%", {"cmap": "rocket", "vmin": 0.0, "vmax": 1.0})):
            shown = table.iloc[::-1]  # v_max grows upwards, as on the surface
            shown.index = [f"{v:.2f}" for v in shown.index]
            sns.heatmap(shown, ax=ax, annot=annot, fmt=fmt, annot_kws={"fontsize": 6},
                        cbar_kws={"label": label}, **kw)
            ax.set(xlabel="N (agents)", ylabel="$v_{max}$ (m/s)",
                   title=f"{label} (mean over seeds)")
            ax.tick_params(axis="y", labelrotation=0)  # upright speeds: rotated, 0.45 and 0.48 run into each other
        tp = training_point
        if tp is not None:
            n, v = tp
            z_tp = ret.loc[v, n]
            ax3.scatter([n], [v], [z_tp], color="blue", s=50, depthshade=False, zorder=10)
            ax3.plot([n, n], [v, v], [np.nanmin(z), z_tp], color="blue", lw=1.5, zorder=10)  # a stem to find it
            col, row = ns.index(n) + 0.5, (len(vs) - 1 - vs.index(v)) + 0.5
            for ax in (ax_r, ax_a):
                ax.plot([col], [row], "o", mfc="none", mec="blue", ms=16, mew=2.2,
                        label=f"training point N={n}, v={v:g}")  # named in the title: a legend would cover cells
        eps = episodes
        tp_txt = f"blue: training point N={tp[0]}, $v_{{max}}$={tp[1]:g}" if tp else "training point not on the grid"
        fig.suptitle("Zero-shot generalization of the learned prober over swarm size and speed: "
                     f"mean over {seeds} seed(s), {eps} episodes per grid point; {tp_txt}", fontsize=10)
    return save_figure(fig, out_dir, "generalization_surface", dpi)


def fig_confidence_histograms(episodes: pd.DataFrame, experiment: str, out_dir: Path | str, *, accuracy: float,
                              correct: int, chance: float, posterior: str, ece: float,
                              paper_accuracy: float | None = None, references: dict | None = None,
                              footer: str | None = None, dpi: int = 150, bins: int = 20) -> Written:
    """Confidence of wrong (red, left) and correct (blue, right) predictions; the accuracy beside the record's
    references ({"oracle bound": 0.988, "passive classifier": 1.0}) and the paper, the posterior that gave the
    confidence and its ECE in the title.

    episodes, accuracy, correct, chance, posterior, ece: isli.report.figure_tables.confidence_split (the learned
    prober's scored episodes). Paper Figs. confidence_test / confidence_test_speed.
    """
    e = episodes
    hit = e["correct"].astype(bool)
    n_agents = sorted(e["num_agents"].unique())
    speeds = sorted(e["v_max"].unique())
    with style():
        fig = new_figure(8.0, 3.8, footer)
        ax_w, ax_c = fig.subplots(1, 2, sharey=True)
        for ax, part, color, what in ((ax_w, e[~hit], "tab:red", "wrong"),
                                      (ax_c, e[hit], "tab:blue", "correct")):
            if len(part):
                sns.histplot(part["confidence"], bins=bins, binrange=(0, 1), color=color, ax=ax)
            else:
                ax.text(0.5, 0.5, f"no {what} predictions", ha="center", va="center",
                        transform=ax.transAxes, color="0.4")
            ax.axvline(chance, color="0.3", ls=":", lw=1, label=f"chance 1/N = {chance:.3f}")
            ax.set(xlim=(0, 1), xlabel="confidence (final posterior of the guess)",
                   title=f"{what} predictions (n={len(part)})")
        ax_w.set_ylabel("episodes")
        ax_c.legend(loc="upper left", fontsize=7)
        beside = [f"{name} {value:.1%}" for name, value in (references or {}).items()] + [f"chance {chance:.1%}"]
        beside += [f"paper {paper_accuracy:.1%}"] if paper_accuracy is not None else []
        fig.suptitle(f"{experiment}: N={'/'.join(map(str, n_agents))}, "
                     f"$v_{{max}}$={'/'.join(f'{v:g}' for v in speeds)} m/s · "
                     f"accuracy {accuracy:.1%} ({correct}/{len(e)})\n{' · '.join(beside)}\n"
                     f"confidence: the posterior {posterior}; ECE {ece:.3f}", fontsize=9)
    return save_figure(fig, out_dir, experiment, dpi)


def fig_reliability_diagram(tables: pd.DataFrame, out_dir: Path | str, *, bins: int, footer: str | None = None,
                            dpi: int = 150) -> Written:
    """Accuracy per confidence bin against the diagonal, with count bars, one column per experiment.

    tables: isli.report.figure_tables.reliability_by_experiment (the summary's bins, with experiment, ece, n).
    """
    experiments = list(dict.fromkeys(tables["experiment"]))
    width = 1.0 / bins
    with style():
        fig = new_figure(3.6 * len(experiments) + 0.6, 4.8, footer)
        axes = fig.subplots(2, len(experiments), sharex=True, squeeze=False,
                            gridspec_kw={"height_ratios": [3, 1]})
        for j, exp in enumerate(experiments):
            table = tables[tables["experiment"] == exp]
            top, bottom = axes[0, j], axes[1, j]
            centres = table["lower"] + width / 2
            top.bar(centres, table["accuracy"].fillna(0), width=width * 0.95, color="tab:blue",
                    edgecolor="white", label="accuracy")
            top.hlines(table["mean_confidence"], table["lower"] + 0.1 * width, table["upper"] - 0.1 * width,
                       colors="tab:red", lw=2.2, label="mean confidence in bin")
            top.plot([0, 1], [0, 1], "--", color="0.3", lw=1, label="perfect calibration")
            top.set(xlim=(0, 1), ylim=(0, 1),
                    title=f"{exp} · ECE {table['ece'].iloc[0]:.3f} · n={int(table['n'].iloc[0])}")
            bottom.bar(centres, table["count"], width=width * 0.95, color="0.5")
            bottom.set(xlabel="confidence", ylabel="count" if j == 0 else "")
            if j == 0:
                top.set_ylabel("accuracy")
                top.legend(loc="upper left", fontsize=7)
        fig.suptitle(f"Reliability of the learned prober's confidence ({bins} equal-width bins)", fontsize=10)
    return save_figure(fig, out_dir, "reliability_diagram", dpi)


def _ordered(values, order) -> list:
    present = list(dict.fromkeys(values))
    return [v for v in order if v in present] + [v for v in present if v not in order]


def fig_baseline_comparison(table: pd.DataFrame, out_dir: Path | str, *, footer: str | None = None,
                            dpi: int = 150) -> Written:
    """Leader-identification accuracy per prober and env setting, 95% Wilson intervals, chance 1/N; one panel per
    v_max, and the title names the swarm sizes each bar pools.

    table: isli.report.figure_tables.baseline_accuracy (v_max, env_setting, prober, accuracy, ci_lo, ci_hi, chance,
    sizes).
    """
    t = table if "v_max" in table else table.assign(v_max=np.nan)
    settings = _ordered(t["env_setting"], SETTING_ORDER)
    probers = _ordered(t["prober"], PROBER_ORDER)
    speeds = sorted(t["v_max"].unique())
    colors = dict(zip(probers, sns.color_palette("colorblind", len(probers))))
    group = 0.8
    bar = group / len(probers)
    with style():
        fig = new_figure((1.9 * len(settings) + 0.6) * len(speeds) + 2.2, 4.0, footer)
        axes = fig.subplots(1, len(speeds), sharey=True, squeeze=False)[0]
        for ax, speed in zip(axes, speeds):
            panel = t[(t["v_max"] == speed) | (t["v_max"].isna() & np.isnan(speed))]
            for i, prober in enumerate(probers):
                d = panel[panel["prober"] == prober].set_index("env_setting").reindex(settings)
                x = np.arange(len(settings)) - group / 2 + (i + 0.5) * bar
                err = np.vstack([d["accuracy"] - d["ci_lo"], d["ci_hi"] - d["accuracy"]])
                ax.bar(x, d["accuracy"], width=bar * 0.95, color=colors[prober], label=prober)
                ax.errorbar(x, d["accuracy"], yerr=err, fmt="none", ecolor="0.15", capsize=2, lw=1)
            for k, setting in enumerate(settings):
                chance = panel.loc[panel["env_setting"] == setting, "chance"]  # mean(1/N) of the setting
                if len(chance):
                    ax.hlines(chance.iloc[0], k - group / 2, k + group / 2, colors="black", linestyles="--", lw=1.2,
                              label="chance 1/N" if k == 0 else None)
            ax.set_xticks(range(len(settings)), settings)
            ax.set(ylim=(0, 1.02), xlabel="environment setting",
                   title="" if np.isnan(speed) else f"$v_{{max}}$ = {speed:g} m/s")
        axes[0].set_ylabel("leader-identification accuracy")
        axes[-1].legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
        sizes = "/".join(map(str, sorted({int(n) for cell in t["sizes"] for n in str(cell).split("/")}))) \
            if "sizes" in t else "?"
        fig.suptitle(f"Accuracy per prober, each bar pooling N = {sizes} "
                     "(bars: 95% Wilson intervals; dashed: chance 1/N)", fontsize=10)
    written = save_figure(fig, out_dir, "baseline_comparison", dpi)
    csv = Path(out_dir) / "baseline_comparison.csv"
    t.to_csv(csv, index=False)
    written.append(csv)
    written.table = t
    return written
