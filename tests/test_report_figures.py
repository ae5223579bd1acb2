"""The figures module: each figure from small synthetic tables, the loaders from synthetic run folders."""
from __future__ import annotations

import inspect
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba
from PIL import Image

from isli.report import figure_tables as tables
from isli.report import figures, loaders
from isli.estimator.metrics import expected_calibration_error, wilson_interval

from isli.report.plots.episode import _views
from isli.report.frames import bootstrap_mean_ci, disconnection_event, final_returns, pick_small_swarm_episode


DPI = 30
RNG = np.random.default_rng(0)


# ------------------------------------------------------------------ synthetic data (the contract)

def make_metrics(archs=("ds", "tgr"), seeds=3, updates=6) -> pd.DataFrame:
    rows = []
    for a, arch in enumerate(archs):
        for seed in range(seeds):
            for u in range(updates):
                rows.append({"arch": arch, "run_id": f"r-{arch}", "update": u, "seed": seed,
                             "env_steps": (u + 1) * 1000, "episode_return": a * 10 + u + seed,
                             "episode_length": 100, "r_mli": 0.0, "r_ld": 0.0, "r_as": 0.0,
                             "leader_share": 0.1, "argmax_correct": 0.05 * seed, "episodes_done": 4,
                             "loss_total": 0.0, "loss_actor": 0.0,
                             "loss_value": 0.0, "entropy": 1.0, "approx_kl": 0.0,
                             "steps_per_sec": 1e4, "wall_time_s": float(u)})
    return pd.DataFrame(rows)


def make_surface(ns=(6, 10, 15, 19), vs=(0.23, 0.3, 0.5), seeds=2, probers=None) -> pd.DataFrame:
    """The learned prober's accuracy is 0.5 + 0.01 N; any other prober listed scores 1.0 (as the oracle nearly
    does), so a figure that mixes them in shows it."""
    rows = [{"num_agents": n, "v_max": v, "seed": s, "episodes": 10, "mean_return": 100 - n - 50 * v + s,
             "accuracy": 0.5 + 0.01 * n if p == "learned" else 1.0, "mean_confidence": 0.6,
             "mean_time_to_id_s": 20.0, "is_training_point": (n == 15 and v == 0.3),
             **({} if probers is None else {"prober": p, "env_setting": "isli"})}
            for p in (probers or ["learned"]) for n in ns for v in vs for s in range(seeds)]
    return pd.DataFrame(rows)


def make_episodes(experiment="confidence_n19", n=19, v=0.3, count=40, probers=("learned",),
                  settings=("isli",)) -> pd.DataFrame:
    rows = []
    for prober in probers:
        for setting in settings:
            for i in range(count):
                conf = float(RNG.uniform(0, 1))
                correct = bool(RNG.uniform() < conf)
                rows.append({"experiment": experiment, "prober": prober, "env_setting": setting,
                             "num_agents": n, "v_max": v, "seed": 0, "episode": i, "leader": 0,
                             "prediction": 0 if correct else 1, "confidence": conf, "correct": correct,
                             "episode_return": 1.0, "identified": correct,
                             "time_to_id_s": 10.0 if correct else float("inf")})
    return pd.DataFrame(rows)


def record_reliability(episodes: pd.DataFrame) -> pd.DataFrame:
    """reliability.parquet as an eval record writes it (isli.evaluate.tables.reliability), per experiment."""
    from isli.evaluate.tables import reliability

    return pd.concat([reliability(e.assign(action_repeat=1), 10).assign(experiment=name)
                      for name, e in episodes.groupby("experiment", sort=False)], ignore_index=True)


def make_posterior(experiment="generalization", sizes=(12, 8, 6), steps=20, hide_step=None,
                   hidden=(1, 6)) -> pd.DataFrame:
    rows = []
    for ep, n in enumerate(sizes):
        for k in range(steps):
            lead = min(0.9, 1.0 / n + 0.05 * k)
            if hide_step is not None and k >= hide_step:
                lead = max(0.3, lead - 0.4) if k == hide_step + 1 else lead
            for a in range(n):
                p = lead if a == 0 else (1 - lead) / (n - 1)
                visible = not (hide_step is not None and k >= hide_step and a in hidden)
                rows.append({"experiment": experiment, "episode": ep, "step": k, "time_s": k * 0.5,
                             "agent": a, "posterior": p, "is_leader": a == 0, "visible": visible})
    return pd.DataFrame(rows)


def make_trajectory(steps=30, n=7) -> dict:
    t = np.arange(steps)[:, None]
    base = np.stack([0.1 * t + RNG.normal(0, 0.3, (steps, n)), RNG.normal(0, 0.3, (steps, n))], axis=-1)
    return {"positions": base, "headings": RNG.uniform(-np.pi, np.pi, (steps, n)),
            "prober": np.concatenate([0.1 * t - 2.0, np.ones((steps, 1))], axis=1),
            "goal": np.array([12.0, 0.0]), "leader": np.array(2), "r_p": np.array(0.3),
            "dt": np.array(0.5)}


def titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes]


def assert_files(written, suffixes=(".png", ".pdf")):
    assert sorted(p.suffix for p in written) == sorted(suffixes)
    for p in written:
        assert p.is_file() and p.stat().st_size > 0, p


# ------------------------------------------------------------------ statistics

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


# ------------------------------------------------------------------ figures from tables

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
    split = tables.confidence_split(e, "confidence_n19", paper_accuracy=0.758, posterior="snapshot")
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
    assert f"accuracy {e['correct'].mean():.1%}" in sup and "paper: 75.8%" in sup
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


# ------------------------------------------------------------------ loaders from run folders

def _run(root: Path, run_id: str, files: dict, **row) -> dict:
    folder = root / run_id
    folder.mkdir(parents=True)
    for name, data in files.items():
        if isinstance(data, pd.DataFrame):
            data.to_parquet(folder / name)
        elif name.endswith(".npz"):
            np.savez(folder / name, **data)
        else:
            (folder / name).write_text(json.dumps(data))
    paper = {"paper_accuracy": row.pop("paper_accuracy")} if "paper_accuracy" in row else {}  # as eval summaries carry it
    (folder / "summary.json").write_text(json.dumps({"machine": "2-core CPU", **paper}))
    base = {"run_id": run_id, "job_type": "eval", "sweep": None, "arch": "tgr", "status": "completed",
            "overrides": "", "env_steps": 1000, "wall_time_s": 1.0, "final_return": 1.0,
            "path": str(folder), "num_seeds": 2, "preset": "cpu", "experiment": None, "source_run": "t1",
            "ppo.clip_eps": 0.2, "ppo.ent_coef": 0.01, "model.d_model": 128, "model.n_layers": 2}
    return {**base, **row}


@pytest.fixture
def runs_root(tmp_path) -> tuple[Path, pd.DataFrame]:
    root = tmp_path / "outputs"
    aids = {"env": {"num_agents": 15}, "curriculum": {"fade_fraction": 0.5, "r_p": 0.3},
            "ppo": {"leader_coef": 1.0, "imitation_coef": 1.0}}
    rows = [_run(root, f"a-{arch}", {"metrics.parquet": make_metrics(archs=(arch,)), "config.yaml": aids},
                 job_type="train", sweep="arch_comparison", arch=arch) for arch in ("ds", "tgr")]
    rows.append(_run(root, "g0", {"metrics.parquet": make_metrics(archs=("tgr",))}, job_type="train",
                     sweep="grid_search"))
    rows.append(_run(root, "g1", {}, job_type="train", sweep="grid_search", status="failed", **{"ppo.clip_eps": 0.3}))
    post = make_posterior()
    disc = make_posterior("disconnection", sizes=(7,), hide_step=10)
    rows += [
        _run(root, "e-gen", {"surface.parquet": make_surface(probers=("learned", "oracle_station")),
                             "posterior.parquet": post,
                             "trajectory.npz": make_trajectory(),
                             "meta.json": {"experiment": "generalization", "num_agents": 15, "v_max": 0.3,
                                           "hide_time_s": None, "hidden_agents": []}},
             experiment="generalization"),
        _run(root, "e-c19", {"episodes.parquet": make_episodes("confidence_n19"),
                             "reliability.parquet": record_reliability(make_episodes("confidence_n19")),
                             "config.yaml": {"eval": {"estimator": {"mode": "recursive"}}}},
             experiment="confidence_n19", paper_accuracy=0.758),
        _run(root, "e-c19f", {"episodes.parquet": make_episodes("confidence_n19_fast", v=0.5),
                              "reliability.parquet": record_reliability(make_episodes("confidence_n19_fast", v=0.5))},
             experiment="confidence_n19_fast"),
        _run(root, "e-disc", {"posterior.parquet": disc,
                              "meta.json": {"experiment": "disconnection", "num_agents": 7, "v_max": 0.3,
                                            "hide_time_s": 5.0, "hidden_agents": [1, 6]}},
             experiment="disconnection"),
        _run(root, "e-base", {"episodes.parquet": make_episodes("baselines", n=15, count=10,
                                                                 probers=("learned", "random"),
                                                                 settings=("isli", "obs_noise"))},
             experiment="baselines"),
    ]
    return root, pd.DataFrame(rows)


def test_every_loader_feeds_its_figure(runs_root):
    _, index = runs_root
    for name, spec in figures.REGISTRY.items():
        kwargs, runs = spec.load(index)
        if spec.tabulate is not None:  # the loader's inputs -> the tables the figure draws
            kwargs = spec.tabulate(**kwargs)
        inspect.signature(spec.draw).bind(**kwargs, out_dir=".", footer="", dpi=DPI)  # a mismatch raises
        assert len(runs) >= 1 and runs["job_type"].nunique() == 1, name
    kwargs, _ = loaders.load_posterior_timeline(index)
    assert set(kwargs["posterior"]["experiment"]) == {"generalization"}
    grid = tables.surface_grid(**loaders.load_generalization(index)[0])  # the learned prober's alone, not the oracle's
    assert grid["accuracy"].to_numpy() == pytest.approx(np.tile([0.56, 0.60, 0.65, 0.69], (3, 1)))
    assert grid["episodes"] == 20 and grid["training_point"] == (15, 0.3)
    kwargs, _ = loaders.load_disconnection(index)
    assert kwargs["meta"]["hidden_agents"] == [1, 6]
    kwargs, _ = loaders.load_trajectory(index)
    assert kwargs["traj"]["positions"].shape == (30, 7, 2)
    kwargs, runs = loaders.load_grid_search(index)
    assert list(runs["run_id"]) == ["g0", "g1"] and set(kwargs["metrics"]["run_id"]) == {"g0"}
    kwargs, _ = loaders.load_targeting_curves(index)  # labelled by what tells their recipes apart
    labels = dict(zip(kwargs["metrics"]["run_id"], kwargs["metrics"]["label"]))
    assert labels == {"a-ds": "DS, teacher=station", "a-tgr": "TGR (ours), teacher=station", "g0": "TGR (ours), teacher=–"}


def test_targeting_curves_weigh_updates_by_their_episodes(tmp_path):
    m = make_metrics(archs=("tgr",), seeds=1, updates=2).assign(label="r", num_agents=15)
    m["argmax_correct"], m["episodes_done"] = [1.0, 0.0], [1, 3]  # one hit in 4 episodes: 0.25, not 0.5
    written = figures.fig_targeting_curves(**tables.targeting_curves(m, window=2), out_dir=tmp_path, footer="", dpi=DPI)
    assert (tmp_path / "targeting_curves.png").stat().st_size > 0
    right = written.figure.axes[1].lines[0].get_ydata()
    assert right[0] == pytest.approx(1.0) and right[-1] == pytest.approx(0.25)


def test_build_all_writes_files_and_index(runs_root, tmp_path):
    root, index = runs_root
    out = tmp_path / "figs"
    only = ["grid_search_table", "confidence_histograms_n19", "baseline_comparison"]
    report = figures.build_all(index, out, dpi=DPI, only=only)
    assert report.skipped == [] and report.failed == []
    assert [n for n in dict.fromkeys(n for n, _, _ in report.written)] == only
    files = {p.name for _, p, _ in report.written}
    assert files == {"grid_search.md", "grid_search.csv", "confidence_n19.png", "confidence_n19.pdf",
                     "baseline_comparison.png", "baseline_comparison.pdf", "baseline_comparison.csv"}
    assert all((out / f).stat().st_size > 0 for f in files)
    index_md = figures.write_index(report, out, root).read_text()
    assert "[confidence_n19.png](confidence_n19.png)" in index_md and "`make sweep-grid`" in index_md
    assert "--only baseline_comparison" in index_md and "e-base" in index_md


def test_footer_names_preset_machine_and_run(runs_root):
    _, index = runs_root
    kwargs, runs = loaders.load_confidence(index, "confidence_n19")
    assert loaders.provenance(runs) == "cpu preset · 2-core CPU · run e-c19"
    assert loaders.provenance(pd.DataFrame()) == "preset ?"
    assert set(kwargs["episodes"]["prober"]) == {"learned"} and kwargs["paper_accuracy"] == 0.758
    assert kwargs["posterior"] == "recursive"  # the mode the record was scored with, from its config.yaml


def test_return_curves_fall_back_to_all_train_runs(runs_root):
    _, index = runs_root
    kwargs, runs = loaders.load_return_curves(index[index["sweep"] != "arch_comparison"])
    assert kwargs["source"].startswith("all train runs") and list(runs["run_id"]) == ["g0"]


def test_latest_eval_run_by_folder_mtime_and_file(runs_root):
    root, index = runs_root
    extra = _run(root, "e-c19-new", {"episodes.parquet": make_episodes("confidence_n19")},
                 experiment="confidence_n19")
    newer = pd.concat([index, pd.DataFrame([extra])], ignore_index=True)
    os.utime(root / "e-c19", (1_000, 1_000))
    assert loaders.latest_eval_run(newer, "confidence_n19", "episodes.parquet")["run_id"] == "e-c19-new"
    os.utime(root / "e-c19-new", (500, 500))  # now the older one
    assert loaders.latest_eval_run(newer, "confidence_n19", "episodes.parquet")["run_id"] == "e-c19"
    with pytest.raises(figures.MissingInputs, match="has no surface.parquet"):
        loaders.latest_eval_run(newer, "confidence_n19", "surface.parquet")


def test_missing_inputs_are_skipped_with_the_command(tmp_path, capsys):
    report = figures.build_all(pd.DataFrame(), tmp_path / "figs", dpi=DPI)
    assert report.written == [] and report.failed == []
    assert [n for n, _ in report.skipped] == list(figures.REGISTRY)
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(figures.REGISTRY)
    assert "return_curves: no runs of sweep arch_comparison (nor other train runs that did not fail) — run `make sweep-arch`" in lines
    assert all(" — run `" in line for line in lines)
    assert not (tmp_path / "figs").exists() or not any((tmp_path / "figs").iterdir())


def test_a_run_without_its_file_is_named(runs_root, capsys):
    _, index = runs_root
    (Path(index.loc[index["run_id"] == "e-disc", "path"].iloc[0]) / "meta.json").unlink()
    report = figures.build_all(index, Path(index["path"].iloc[0]).parent / "figs",
                               dpi=DPI, only=["disconnection_timeline"])
    assert report.written == []
    assert report.skipped[0][1].startswith("eval run e-disc (disconnection) has no meta.json")


def test_main_without_a_root_exits_zero(tmp_path, capsys):
    code = figures.main(["--root", str(tmp_path / "nowhere"), "--out", str(tmp_path / "figs")])
    assert code == 0
    out = capsys.readouterr().out
    assert "no run folder" in out and "skipped" in out
    assert (tmp_path / "figs" / "INDEX.md").is_file()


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


def test_every_skip_hint_on_a_fresh_clone_can_be_run_as_printed(tmp_path, monkeypatch, capsys):
    """Nothing under --root: the figures fall back to the shipped prober, and each figure that cannot be drawn
    names a command that runs: an evaluation hint names its run (python -m isli.evaluate needs run=)."""
    import re
    import shlex

    from conftest import ROOT, compose_eval

    monkeypatch.chdir(ROOT)
    assert figures.main(["--root", str(tmp_path / "empty"), "--out", str(tmp_path / "figs"),
                         "--only", "confidence_histograms_n19", "disconnection_timeline", "baseline_comparison",
                         "reliability_diagram"]) == 0
    hints = re.findall(r"run `([^`]+)`", capsys.readouterr().out)
    evaluations = [shlex.split(h)[3:] for h in hints if h.startswith("python -m isli.evaluate")]
    assert len(evaluations) == 4, hints
    for overrides in evaluations:
        assert any(o.startswith("run=") for o in overrides), overrides
        assert (ROOT / next(o for o in overrides if o.startswith("run="))[4:] / "summary.json").is_file()
        compose_eval(overrides)  # a config the evaluation composes, as printed
