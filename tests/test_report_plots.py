"""isli/report/plots, frames and figure_tables: each figure drawn from small synthetic tables."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba
from PIL import Image

from isli.report import figure_tables as tables
from isli.report import figures
from isli.estimator.metrics import expected_calibration_error, wilson_interval

from isli.report.plots.episode import _views
from isli.report.frames import bootstrap_mean_ci, disconnection_event, final_returns, pick_small_swarm_episode
from report_fixtures import (DPI, assert_files, make_episodes, make_metrics, make_posterior, make_surface,
                             make_trajectory, record_reliability, titles)


def test_the_figure_ece_and_the_summary_ece_agree_on_ties_at_bin_edges(tmp_path):
    """A confidence of exactly 0.5 (a tie of two agents) once fell in bin (0.4, 0.5] in the figure and in
    [0.5, 0.6) in the summary; the two ECEs then differed (0.275 against 0.225 here)."""
    conf = np.array([0.5, 0.5, 0.55, 0.45])
    correct = np.array([1, 1, 0, 0], bool)
    e = make_episodes("confidence_n19").head(len(conf)).assign(confidence=conf, correct=correct)
    written = figures.fig_reliability_diagram(**tables.reliability_of_records(record_reliability(e)),
                                              out_dir=tmp_path, dpi=DPI)
    # by hand, bins [lo, hi): [0.4, 0.5) holds 0.45 (wrong); [0.5, 0.6) holds 0.5, 0.5, 0.55 (2 of 3 right)
    ece = 1 / 4 * abs(0.0 - 0.45) + 3 / 4 * abs(2 / 3 - (0.5 + 0.5 + 0.55) / 3)
    assert ece == pytest.approx(0.225)
    assert expected_calibration_error(conf, correct) == pytest.approx(ece)
    assert written.figure.axes[0].get_title() == f"confidence_n19 · ECE {ece:.3f} · n=4"


def test_bootstrap_band_brackets_the_mean_and_collapses_for_constant_seeds():
    vals = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 5.0, 5.0, 5.0], [1.0, np.nan, 3.0, np.nan]])
    lo, hi = bootstrap_mean_ci(vals, n_boot=500)
    assert lo[0] < 2.5 < hi[0] and 1.0 <= lo[0] and hi[0] <= 4.0
    assert lo[1] == hi[1] == 5.0
    assert lo[2] <= 2.0 <= hi[2]


def test_return_curves(tmp_path):
    written = figures.fig_return_curves(**tables.return_bands(make_metrics(), "sweep arch_comparison", window=1),
                                        out_dir=tmp_path, footer="cpu preset · 2-core CPU", dpi=DPI)
    assert_files(written)
    fig = written.figure
    assert len(fig.axes) == 2 and not fig.axes[1].axison  # the plot, and the row below it that holds the legend
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 2 and len(ax.collections) == 2  # one line and one band per arch
    title = ax.get_title()
    assert "per encoder" in title and "mean over seeds" in title and "95% bootstrap CI" in title
    assert [t.get_text() for t in fig.axes[1].get_legend().get_texts()] == ["DS (n=3)", "TGR (ours) (n=3)"]
    assert any("cpu preset · 2-core CPU" in t.get_text() for t in fig.texts)
    tgr = next(line for line in ax.get_lines() if line.get_label().startswith("TGR"))
    assert tgr.get_ydata()[-1] == pytest.approx(10 + 5 + 1)  # mean over seeds 0, 1, 2 at the last update
    smooth = tables.return_bands(make_metrics(), "sweep arch_comparison", window=2)["bands"]
    assert smooth[smooth["arch"] == "tgr"]["mean"].iloc[-1] == pytest.approx(10 + 4.5 + 1)  # updates 4 and 5


def test_generalization_surface_marks_the_training_point(tmp_path):
    written = figures.fig_generalization_surface(**tables.surface_grid(make_surface()), out_dir=tmp_path, dpi=DPI)
    assert_files(written)
    fig = written.figure
    assert fig.axes[0].name == "3d"
    assert titles(fig)[:3] == ["mean return", "mean return (mean over seeds)", "accuracy (mean over seeds)"]
    # heatmap rows run v = 0.5, 0.3, 0.23 from the top; N = 15 is column 2 -> centre (2.5, 1.5)
    marks = [line for line in fig.axes[1].get_lines() if line.get_marker() == "o"]
    assert len(marks) == 1 and (marks[0].get_xdata()[0], marks[0].get_ydata()[0]) == (2.5, 1.5)
    assert "2 seed(s)" in fig.get_suptitle() and "20 episodes" in fig.get_suptitle()
    # a run trained off the grid (say at N = 6) flags no point, and no point is marked
    off = tables.surface_grid(make_surface().assign(is_training_point=False))
    assert off["training_point"] is None


def test_confidence_histograms(tmp_path):
    e = make_episodes()
    split = tables.confidence_split(e, "confidence_n19", paper_accuracy=0.758, posterior="snapshot",
                                    references={"oracle bound": 0.988, "passive classifier": 1.0})
    assert split["ece"] == pytest.approx(expected_calibration_error(e["confidence"], e["correct"]))
    written = figures.fig_confidence_histograms(**split, out_dir=tmp_path, dpi=DPI)
    assert_files(written)
    assert {p.stem for p in written} == {"confidence_n19"}
    fig = written.figure
    wrong, right = fig.axes
    assert wrong.get_title().startswith("wrong") and right.get_title().startswith("correct")
    assert to_rgba(wrong.patches[0].get_facecolor(), 1) == to_rgba("tab:red", 1)
    assert to_rgba(right.patches[0].get_facecolor(), 1) == to_rgba("tab:blue", 1)
    sup = fig.get_suptitle()
    assert f"accuracy {e['correct'].mean():.1%}" in sup
    assert f"oracle bound 98.8% · passive classifier 100.0% · chance {(1 / e['num_agents']).mean():.1%} · paper 75.8%" in sup
    assert "posterior snapshot (Bayes' rule on the cumulative counts)" in sup and f"ECE {split['ece']:.3f}" in sup
    unknown = tables.confidence_split(e, "confidence_n19")  # a record that does not say which posterior scored it
    assert unknown["posterior"] == "posterior mode unknown"


def test_posterior_timeline_prefers_n8_then_the_smallest(tmp_path):
    written = figures.fig_posterior_timeline(make_posterior(sizes=(12, 8, 6)), tmp_path, dpi=DPI)
    assert_files(written)
    ax = written.figure.axes[0]
    assert "N=8" in ax.get_title() and "episode 1" in ax.get_title()
    assert len(ax.get_lines()) == 8
    leader = next(line for line in ax.get_lines() if line.get_label().startswith("leader"))
    assert leader.get_color() == "black" and leader.get_linewidth() > 2
    assert pick_small_swarm_episode(make_posterior(sizes=(12, 10, 11))) == ("generalization", 1)
    assert "action repeat" not in ax.get_title()
    slow = figures.fig_posterior_timeline(make_posterior(sizes=(8,)).assign(action_repeat=4), tmp_path, dpi=DPI)
    assert "(generalization, action repeat 4, episode 0)" in slow.figure.axes[0].get_title()  # a 5 Hz episode


def test_disconnection_timeline_marks_and_annotates(tmp_path):
    post = make_posterior("disconnection", sizes=(7,), hide_step=10)
    assert disconnection_event(post, {"hide_time_s": None, "hidden_agents": []}) == (5.0, [1, 6])  # from `visible`
    written = figures.fig_disconnection_timeline(post, {"hide_time_s": 5.0, "hidden_agents": [1, 6]}, tmp_path,
                                                 dpi=DPI)
    assert_files(written)
    ax = written.figure.axes[0]
    vlines = [ln for ln in ax.get_lines() if list(ln.get_xdata()) == [5.0, 5.0]]
    assert len(vlines) == 1
    lead = post[(post["agent"] == 0)].set_index("step")["posterior"]
    notes = [t.get_text() for t in ax.texts]
    assert f"before: $p_L$={lead[9]:.1%}" in notes
    assert f"min after: $p_L$={lead[10:].min():.1%}" in notes
    assert any("agents 1, 6 hidden" in n for n in notes)
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--" and "hidden" in ln.get_label()]
    assert len(dashed) == 2


def test_episode_snapshots_and_gif(tmp_path):
    traj = make_trajectory()
    written = figures.fig_episode_snapshots(traj, tmp_path, dpi=DPI)
    assert_files(written)
    fig = written.figure
    assert len(fig.axes) == 6
    assert titles(fig)[0] == "t = 0.0 s" and titles(fig)[-1] == "t = 14.5 s"
    gif = figures.fig_episode_gif(traj, tmp_path, max_frames=6, dpi=DPI)
    assert_files(gif, (".gif",))
    with Image.open(gif[0]) as im:
        assert im.n_frames > 1
    assert gif[0].stat().st_size < figures.fig_episode_gif.__globals__["GIF_MAX_BYTES"]


def test_gif_halves_frames_when_too_large(tmp_path):
    traj = make_trajectory(steps=6)
    gif = figures.fig_episode_gif(traj, tmp_path, max_frames=6, dpi=DPI, max_bytes=1)
    with Image.open(gif[0]) as im:
        assert 1 < im.n_frames <= 4  # 6 frames -> 3 (+ the last step), then it stops halving


def test_grid_search_table(tmp_path):
    combos = [(0.2, 0.01, 256, 4), (0.3, 0.02, 128, 2)]
    runs = pd.DataFrame([{"run_id": f"g{i}", "status": s, "ppo.clip_eps": c, "ppo.ent_coef": e,
                          "model.d_model": d, "model.n_layers": n}
                         for i, ((c, e, d, n), s) in enumerate(zip(combos, ["completed", "failed"]))])
    m = make_metrics(archs=("tgr",), seeds=2, updates=3).assign(run_id="g0")
    m.loc[(m["seed"] == 1) & (m["update"] == 2), "episode_return"] = np.nan  # seed 1: last finite at update 1
    written = figures.fig_grid_search_table(**tables.grid_search_results(runs, m), out_dir=tmp_path, footer="cpu preset")
    assert_files(written, (".md", ".csv"))
    t = written.table
    best = t.iloc[0]
    finals = [2.0, 2.0]  # return = update + seed: seed 0 at update 2, seed 1 at update 1
    assert (best["clip"], best["seeds"], best["status"]) == (0.2, 2, "completed")
    assert best["final_return_mean"] == pytest.approx(np.mean(finals)) and best["final_return_sd"] == 0.0
    assert t.iloc[1]["status"] == "failed" and np.isnan(t.iloc[1]["final_return_mean"])
    md = (tmp_path / "grid_search.md").read_text()
    assert "**2.00 ± 0.00**" in md and "| — |" in md and "cpu preset" in md
    assert pd.read_csv(tmp_path / "grid_search.csv").shape[0] == 2


def test_final_returns_takes_the_last_finite_update():
    m = make_metrics(archs=("tgr",), seeds=1, updates=4)
    m.loc[m["update"] == 3, "episode_return"] = np.nan
    assert final_returns(m)["final_return"].tolist() == [2]


def test_reliability_diagram(tmp_path):
    e = pd.concat([make_episodes("confidence_n19"), make_episodes("confidence_n19_fast", v=0.5)])
    written = figures.fig_reliability_diagram(**tables.reliability_of_records(record_reliability(e)),
                                              out_dir=tmp_path, dpi=DPI)
    assert_files(written)
    fig = written.figure
    assert len(fig.axes) == 4
    ece = expected_calibration_error(e.loc[e["experiment"] == "confidence_n19", "confidence"],
                                     e.loc[e["experiment"] == "confidence_n19", "correct"])
    assert fig.axes[0].get_title() == f"confidence_n19 · ECE {ece:.3f} · n=40"


def test_baseline_comparison(tmp_path):
    e = make_episodes("baselines", n=15, count=20, probers=("learned", "random", "passive"),
                      settings=("isli", "obs_noise"))
    written = figures.fig_baseline_comparison(**tables.baseline_accuracy(e), out_dir=tmp_path, dpi=DPI)
    assert_files(written, (".png", ".pdf", ".csv"))
    t = written.table
    row = t[(t["prober"] == "random") & (t["env_setting"] == "obs_noise")].iloc[0]
    lo, hi = wilson_interval(int(row["correct"]), 20)
    assert (row["ci_lo"], row["ci_hi"]) == (pytest.approx(lo), pytest.approx(hi))
    assert row["chance"] == pytest.approx(1 / 15)
    ax = written.figure.axes[0]
    assert len(ax.patches) == 6 and "chance 1/N" in [h.get_label() for h in ax.collections]
    assert "pooling N = 15" in written.figure.get_suptitle()
    # two speeds get two panels, not one pooled bar
    both = pd.concat([e, make_episodes("baselines", n=8, v=0.5, count=20, probers=("learned",))])
    written = figures.fig_baseline_comparison(**tables.baseline_accuracy(both), out_dir=tmp_path, dpi=DPI)
    assert [a.get_title() for a in written.figure.axes] == ["$v_{max}$ = 0.3 m/s", "$v_{max}$ = 0.5 m/s"]
    assert "pooling N = 8/15 " in written.figure.get_suptitle()
    fast = written.table[written.table["v_max"] == 0.5]
    assert list(fast["prober"]) == ["learned"] and fast["chance"].iloc[0] == pytest.approx(1 / 8)


def test_episode_views_keep_every_agent_and_the_prober_in_frame():
    traj = make_trajectory(steps=40)
    pts = np.concatenate([traj["positions"], traj["prober"][:, None, :]], axis=1)
    for smooth in (1, 5):
        centre, half = _views(traj, smooth=smooth)
        assert (np.abs(pts - centre[:, None, :]).max(axis=(1, 2)) < half).all()


def test_plots_draw_tables_and_compute_nothing():
    """issue 14: plots take tables and write files. No module of isli/report/plots aggregates (groupby, agg,
    pivot, rolling, resample) or reaches the estimator; isli/report/figure_tables.py computes what they draw."""
    import ast

    plots = Path(figures.__file__).resolve().parent / "plots"
    forbidden = {"groupby", "agg", "aggregate", "pivot", "pivot_table", "rolling", "resample", "crosstab"}
    found = []
    for path in sorted(plots.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in forbidden:
                found.append(f"{path.name}:{node.lineno} .{node.attr}")
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("isli.estimator"):
                found.append(f"{path.name}:{node.lineno} imports {node.module}")
    assert found == []


def test_the_return_and_targeting_figures_give_one_recipe_one_colour():
    from isli.report.plots.common import palette, recipe_colors

    returns = recipe_colors(["TGR (ours)", "GAT+DS", "GAT+(DS+RN)", "DS"])
    targeting = recipe_colors(["TGR (ours) (3 seeds)", "DS (3 seeds)", "GAT+DS (3 seeds)", "GAT+(DS+RN) (1 seed)"])
    assert list(returns) == ["DS", "GAT+(DS+RN)", "GAT+DS", "TGR (ours)"]  # ours last: drawn on top
    assert [returns[r] for r in returns] == list(palette(4))
    assert all(targeting[f"{r} ({n})"] == returns[r] for r, n in
               [("TGR (ours)", "3 seeds"), ("DS", "3 seeds"), ("GAT+DS", "3 seeds"), ("GAT+(DS+RN)", "1 seed")])
