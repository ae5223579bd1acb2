"""isli/report/figures.py and loaders.py: the figures found, loaded and drawn from synthetic run folders, and the
hints of those that cannot be drawn."""
from __future__ import annotations

import inspect
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from isli.report import figure_tables as tables
from isli.report import figures, loaders
from isli.report.provenance import provenance
from report_fixtures import DPI, make_episodes, make_metrics, run_folder, runs_root  # noqa: F401 (runs_root: a pytest fixture)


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
    assert provenance(runs) == "cpu preset · 2-core CPU · run e-c19"
    assert provenance(pd.DataFrame()) == "preset ?"
    assert set(kwargs["episodes"]["prober"]) == {"learned"} and kwargs["paper_accuracy"] == 0.758
    assert kwargs["posterior"] == "recursive"  # the mode the record was scored with, from its config.yaml


def test_return_curves_fall_back_to_all_train_runs(runs_root):
    _, index = runs_root
    kwargs, runs = loaders.load_return_curves(index[index["sweep"] != "arch_comparison"])
    assert kwargs["source"] == "every train run under the root" and list(runs["run_id"]) == ["g0"]


def test_return_curves_leave_out_a_run_still_training(runs_root):
    _, index = runs_root
    train_only = index[index["sweep"] != "arch_comparison"]  # g0 completed and g1 failed: the curves are g0's
    kwargs, runs = loaders.load_return_curves(train_only)
    assert list(runs["run_id"]) == ["g0"] and kwargs["unfinished"] == []
    still = train_only.assign(status=train_only["status"].where(train_only["run_id"] != "g0", "running"))
    with pytest.raises(figures.MissingInputs, match=r"no completed train run yet \(g0 still to finish\)"):
        loaders.load_return_curves(still)


def test_latest_eval_run_by_folder_mtime_and_file(runs_root):
    root, index = runs_root
    extra = run_folder(root, "e-c19-new", {"episodes.parquet": make_episodes("confidence_n19")},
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


def test_main_without_a_root_exits_zero(tmp_path, capsys, shipped_prober_alone):
    code = figures.main(["--root", str(tmp_path / "nowhere"), "--out", str(tmp_path / "figs")])
    assert code == 0
    out = capsys.readouterr().out
    assert "no run folder" in out and "skipped" in out
    assert (tmp_path / "figs" / "INDEX.md").is_file()


@pytest.fixture
def shipped_prober_alone(tmp_path, monkeypatch) -> Path:
    """A shipped root holding the shipped prober and none of the evaluation records shipped beside it."""
    import shutil

    import isli.runs.record
    from conftest import ROOT

    root = tmp_path / "trained"
    shutil.copytree(ROOT / "trained" / "runs" / "tgr-a81e9c31f3", root / "runs" / "tgr-a81e9c31f3")
    monkeypatch.setattr(isli.runs.record, "SHIPPED_ROOT", root)
    return root


def test_every_skip_hint_on_a_fresh_clone_can_be_run_as_printed(tmp_path, monkeypatch, capsys, shipped_prober_alone):
    """Nothing under --root and no shipped evaluation records: the figures fall back to the shipped prober, and each
    figure that cannot be drawn names a command that runs: an evaluation hint names its run (python -m
    isli.evaluate needs run=)."""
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


def test_a_fresh_clone_draws_every_gallery_figure_from_the_shipped_records(tmp_path, monkeypatch, capsys):
    """Nothing under --root: every figure of the README's gallery is drawn from the evaluation records shipped in
    trained/evals/ (isli.runs.ship) beside the shipped prober; only the grid search, which needs its sweep, is not."""
    import re

    from conftest import ROOT

    monkeypatch.chdir(ROOT)
    assert figures.main(["--root", str(tmp_path / "empty"), "--out", str(tmp_path / "figs"), "--dpi", str(DPI)]) == 0
    out = capsys.readouterr().out
    gallery = set(re.findall(r"docs/figures/([\w.]+\.(?:png|gif))", (ROOT / "README.md").read_text()))
    drawn = {p.name for p in (tmp_path / "figs").iterdir()}
    assert len(gallery) >= 11 and gallery <= drawn, sorted(gallery - drawn)
    assert "skipped 1: grid_search_table" in out, out
    shipped = len(list((ROOT / "trained").glob("**/evals/*/summary.json")))  # trained/evals/ and a run folder's
    assert f"using the prober and the {shipped} evaluation record(s) shipped in trained/" in out, out
    rows = {line.split(" | ")[1]: line for line in (tmp_path / "figs" / "INDEX.md").read_text().splitlines()
            if line.startswith("| [")}
    for episode_figure in ("episode_snapshots", "episode_gif"):  # the headline 20 Hz episode, not the 5 Hz one
        assert "generalization-" in rows[episode_figure] and "control_rate_5hz-" not in rows[episode_figure]


def test_the_index_names_the_exact_command_of_each_eval_record_a_figure_used():
    """A figure drawn from eval records names each record's own command (its `run=` included); one drawn from train
    runs, or from a record that kept no overrides, names its experiment's or sweep's command."""
    import pandas as pd

    command = "+experiment=confidence_n19 run=trained/runs/tgr-a"
    evals = pd.DataFrame({"job_type": ["eval", "eval"], "run_id": ["c-1", "c-2"], "overrides": [command, command]})
    assert figures.inputs_made_by(evals, "make evaluate") == \
        "`python -m isli.evaluate +experiment=confidence_n19 run=trained/runs/tgr-a`"  # one line for one command
    bare = evals.assign(overrides=["", None])
    assert figures.inputs_made_by(bare, "make evaluate") == "`make evaluate`"
    train = pd.DataFrame({"job_type": ["train"], "run_id": ["tgr-a"], "overrides": ["+arch=tgr"]})
    assert figures.inputs_made_by(train, "make sweep-arch") == "`make sweep-arch`"
    mixed = pd.concat([evals.iloc[:1], train], ignore_index=True)
    assert figures.inputs_made_by(mixed, "make train") == \
        "`python -m isli.evaluate +experiment=confidence_n19 run=trained/runs/tgr-a`; `make train`"


def test_the_confidence_figure_reads_its_bound_and_passive_classifier_from_the_record():
    """The best oracle of the record's set C, 20 Hz conditions, and its motion classifier; other settings and
    control rates are not mixed in, and a reference the record lacks is left out."""
    from isli.report.frames import condition_references

    conditions = [{"prober": "learned", "env_setting": "isli", "action_repeat": 1, "accuracy": 0.6},
                  {"prober": "oracle_station", "env_setting": "isli", "action_repeat": 1, "accuracy": 0.885},
                  {"prober": "oracle_intercept", "env_setting": "isli", "action_repeat": 1, "accuracy": 0.988},
                  {"prober": "oracle_intercept", "env_setting": "set_a", "action_repeat": 1, "accuracy": 0.999},
                  {"prober": "oracle_intercept", "env_setting": "isli", "action_repeat": 4, "accuracy": 0.999},
                  {"prober": "motion_classifier", "env_setting": "isli", "action_repeat": 1, "accuracy": 1.0}]
    assert condition_references(conditions) == {"oracle bound": 0.988, "passive classifier": 1.0}
    assert condition_references(conditions[:1]) == {}
    assert condition_references(conditions, setting="set_a") == {"oracle bound": 0.999}
