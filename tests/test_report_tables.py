"""`python -m isli.report.tables`: result tables from run records, checked against numbers worked out by hand."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from isli.report import tables as report
from isli.report.markdown import headline_markdown
from isli.estimator.metrics import t_interval
from isli.evaluate.tables import accuracy_table, conditions_summary, headline, surface_table
from isli.runs.record import RunRecord


def _train_run(root, arch, returns_per_seed, name="x", sweep="arch_comparison", config=None, status="completed"):
    """A completed train run (of `sweep`) whose seed s logs returns_per_seed[s] at updates 0..U-1."""
    rows = [{"update": u, "seed": s, "env_steps": (u + 1) * 100, "episode_return": float(r),
             "leader_share": 0.1 * s, "r_ld": 2.0}
            for s, seq in enumerate(returns_per_seed) for u, r in enumerate(seq)]
    rec = RunRecord(root / "runs" / f"{arch}-{name}")
    if config is not None:
        rec.write_config(config)
    rec.write_table("metrics.parquet", pd.DataFrame(rows))
    rec.update_summary(run_id=f"{arch}-{name}", job_type="train", sweep=sweep, arch=arch, status=status,
                       preset="cpu", wall_time_s=10.0, created=1.0, machine="2-core CPU")


def _episodes(n_correct, n, num_agents=19, v_max=0.3, prober="learned"):
    return pd.DataFrame({
        "prober": prober, "env_setting": "isli", "action_repeat": 1, "num_agents": num_agents, "v_max": v_max,
        "seed": np.arange(n) % 2, "episode": np.arange(n), "leader": 0,
        "prediction": [0] * n_correct + [1] * (n - n_correct), "correct": [True] * n_correct + [False] * (n - n_correct),
        "confidence": 0.5, "brier": 0.25, "identified": [True] * n_correct + [False] * (n - n_correct),
        "time_to_id_s": [4.0] * n_correct + [math.inf] * (n - n_correct), "episode_return": 1.0,
        "episode_length_s": 20.0})


def _eval_run(root, experiment, episodes, paper=None, name="x", overrides="", mode=None):
    rec = RunRecord(root / "evals" / f"{experiment}-{name}")
    if mode is not None:
        rec.write_config({"eval": {"name": experiment, "estimator": {"mode": mode}}})
    rec.write_table("accuracy.parquet", accuracy_table(episodes))
    rec.write_table("surface.parquet", surface_table(episodes, 6, 0.3))
    prim = episodes[episodes["prober"] == "learned"]
    rec.update_summary(run_id=f"{experiment}-{name}", job_type="eval", experiment=experiment, status="completed",
                       overrides=overrides,
                       arch="tgr", preset="cpu", created=2.0, source_run="tgr-x", paper_accuracy=paper,
                       machine="2-core CPU", **headline(prim, 10), conditions=conditions_summary(episodes, 10))


def test_t_interval_by_hand():
    lo, hi = t_interval(np.array([1.0, 2.0, 3.0]))
    half = 4.302652729911275 * 1.0 / math.sqrt(3)  # t_{0.975, 2} x s / sqrt(n), s = 1
    assert lo == pytest.approx(2.0 - half) and hi == pytest.approx(2.0 + half)
    assert all(math.isnan(x) for x in t_interval(np.array([5.0])))


def test_report_tables_from_run_records(tmp_path):
    root, out = tmp_path / "outputs", tmp_path / "results"
    # 10 updates: the last 10% is update 9 alone; seed finals 9, 19, 29 -> mean 19, s.d. 10
    _train_run(root, "tgr", [list(range(10)), [10 + u for u in range(10)], [20 + u for u in range(10)]])
    _train_run(root, "ds", [[0.0] * 10, [2.0] * 10])
    conf = pd.concat([_episodes(30, 40), _episodes(4, 40, prober="random")], ignore_index=True)
    _eval_run(root, "confidence_n19", conf, paper=0.758)
    written = report.build(root, out, log=lambda *_: None)
    assert {p.name for p in written} >= {"arch_comparison.csv", "identification.csv", "accuracy_by_point.csv",
                                          "RESULTS.md"}

    arch = pd.read_csv(out / "arch_comparison.csv").set_index("arch")
    assert arch.loc["tgr", "seeds"] == 3 and arch.loc["tgr", "final_return_mean"] == pytest.approx(19.0)
    assert arch.loc["tgr", "final_return_sd"] == pytest.approx(10.0)
    assert arch.loc["tgr", "start_return_mean"] == pytest.approx(10.0)  # update 0 of each seed: 0, 10, 20
    assert arch.loc["tgr", "final_return_ci_low"] == pytest.approx(19.0 - 4.302652729911275 * 10 / math.sqrt(3))
    assert arch.loc["ds", "final_return_mean"] == pytest.approx(1.0)
    assert arch.loc["tgr", "env_steps_per_s_all_seeds"] == pytest.approx(3 * 1000 / 10.0)
    assert list(arch.index) == ["tgr", "ds"]  # best first

    ident = pd.read_csv(out / "identification.csv").set_index("prober")
    assert ident.loc["learned", "accuracy"] == pytest.approx(0.75)
    assert ident.loc["learned", "paper_accuracy"] == pytest.approx(0.758)
    assert math.isnan(ident.loc["random", "paper_accuracy"])  # the paper's number belongs to its prober only
    assert ident.loc["random", "accuracy"] == pytest.approx(0.1)
    assert ident.loc["learned", "ci_low"] < 0.75 < ident.loc["learned", "ci_high"]
    assert ident.loc["learned", "median_time_to_id_s"] == pytest.approx(4.0)
    assert ident.loc["learned", "chance"] == pytest.approx(1 / 19)
    page = (out / "RESULTS.md").read_text()
    assert "75.0% [" in page and "75.8%" in page and "2-core CPU" in page
    assert "generalization: no completed eval run" in page  # what is missing is named, with its command
    assert "make generalize" in page


def test_report_tables_of_named_eval_records_keep_each_variant(tmp_path, capsys):
    """--evals: exactly the records named, several of one experiment side by side, each row labelled with the
    estimator's posterior and what else its command changed; an unknown record is one clear line."""
    root, out = tmp_path / "outputs", tmp_path / "results"
    _eval_run(root, "confidence_n19", _episodes(30, 40), name="rec", overrides="run=R output_root=O eval.episodes=40")
    _eval_run(root, "confidence_n19", _episodes(36, 40), name="snap", mode="snapshot",
              overrides="run=R +experiment=confidence_n19 eval.estimator.mode=snapshot")
    report.build(root, out, log=lambda *_: None, evals=["confidence_n19-snap", "confidence_n19-rec"])
    ident = pd.read_csv(out / "identification.csv", keep_default_na=False)
    assert list(ident["eval_run"]) == ["confidence_n19-snap", "confidence_n19-rec"]
    assert list(ident["estimator_mode"]) == ["snapshot", "recursive"]
    assert list(ident["variant"]) == ["eval.estimator.mode=snapshot", "eval.episodes=40"]
    assert list(ident["accuracy"]) == [pytest.approx(0.9), pytest.approx(0.75)]
    assert report.main(["--root", str(root), "--out", str(out), "--evals", "confidence_n19-nope"]) == 2
    err = capsys.readouterr().err
    assert "confidence_n19-nope" in err and "confidence_n19-rec" in err and "Traceback" not in err


def _seed_episodes(accuracy_per_seed, n=40, prober="learned"):
    """n episodes per seed index s, the first accuracy_per_seed[s] * n of them correct."""
    frames = []
    for s, acc in enumerate(accuracy_per_seed):
        e = _episodes(int(round(acc * n)), n, prober=prober)
        frames.append(e.assign(seed=s, argmax_correct=e["correct"]))
    return pd.concat(frames, ignore_index=True)


def test_seed_spread_pools_the_seeds_of_one_recipe_across_runs(tmp_path):
    """Seeds of one recipe from two training runs (one seed; two vmapped) make one row: accuracies 0.8, 0.9, 0.7
    -> mean 0.8, s.d. 0.1, t_{0.975, 2} x 0.1 / sqrt 3 = 0.248 either side (the top clipped at 1). A run of another recipe is its own row, and
    scripted probers (no trained seeds) are left out."""
    root, out = tmp_path / "outputs", tmp_path / "results"
    recipe = {"env": {"num_agents": 15}, "ppo": {"lr": 3e-4}, "output_root": "x"}
    sources = {"one": dict(recipe, seed=0, num_seeds=1), "two": dict(recipe, seed=1, num_seeds=2, output_root="y"),
               "other": dict(recipe, seed=0, num_seeds=1, ppo={"lr": 1e-3})}
    for name, config in sources.items():
        RunRecord(tmp_path / "trained" / name).write_config(config)
    for name, accs in (("one", [0.8]), ("two", [0.9, 0.7]), ("other", [0.5])):
        episodes = pd.concat([_seed_episodes(accs), _seed_episodes([0.25] * len(accs), prober="oracle_station")])
        _eval_run(root, "confidence_n19", episodes, name=name, overrides=f"run={name} eval.env_settings=[isli]"
                  if name == "two" else f"run={name}")  # picks rows only: still the same variant
        rec = RunRecord(root / "evals" / f"confidence_n19-{name}")
        rec.write_table("episodes.parquet", episodes)
        rec.update_summary(source_path=str(tmp_path / "trained" / name), source_run=name)
    report.build(root, out, log=lambda *_: None,
                 evals=["confidence_n19-one", "confidence_n19-two", "confidence_n19-other"])
    spread = pd.read_csv(out / "identification_seeds.csv")
    assert set(spread["prober"]) == {"learned"}
    pooled = spread[spread["seeds"] == 3].iloc[0]
    assert pooled["accuracy_mean"] == pytest.approx(0.8) and pooled["accuracy_sd"] == pytest.approx(0.1)
    half = 4.302652729911275 * 0.1 / math.sqrt(3)
    assert (pooled["ci_low"], pooled["ci_high"]) == (pytest.approx(0.8 - half), 1.0)  # 0.8 + 0.248 clipped
    assert pooled["per_seed"] == "one/0: 80.0%, two/0: 90.0%, two/1: 70.0%"
    assert pooled["argmax_q_mean"] == pytest.approx(0.8) and pooled["episodes_per_seed"] == 40
    assert pooled["chance"] == pytest.approx(1 / 19)
    # every episode's confidence is 0.5, in one bin: each seed's ECE is |accuracy - 0.5| = 0.3, 0.4, 0.2
    assert (pooled["ece_mean"], pooled["ece_max"]) == (pytest.approx(0.3), pytest.approx(0.4))
    alone = spread[spread["seeds"] == 1].iloc[0]
    assert alone["accuracy_mean"] == pytest.approx(0.5) and math.isnan(alone["ci_low"])
    page = (out / "RESULTS.md").read_text()
    assert "## Spread over trained seeds" in page and "80.0% [" in page and "0.300 / 0.400" in page


def test_report_on_an_empty_root_names_what_to_run(tmp_path, capsys):
    (tmp_path / "outputs").mkdir()
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "RESULTS.md").write_text("the committed tables\n")
    assert report.main(["--root", str(tmp_path / "outputs"), "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "make sweep-arch" in out and "nothing written" in out and "results/gallery/" in out, out
    assert (tmp_path / "r" / "RESULTS.md").read_text() == "the committed tables\n"  # not replaced by an empty page
    hints = [line for line in out.splitlines() if "+experiment=" in line]
    from isli.evaluate.every import best_tgr_run
    from isli.runs.record import SHIPPED_ROOT

    shipped = best_tgr_run(SHIPPED_ROOT)  # the hint names the run make evaluate falls back to, as a user types it
    run_as_typed = Path(shipped["path"]).resolve().relative_to(SHIPPED_ROOT.parent)
    assert hints and all(f"run={run_as_typed}`" in line and f"(the shipped prober, {shipped['run_id']})" in line
                         for line in hints), hints
    assert report.main(["--root", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err


@pytest.mark.e2e  # ten oracle and ghost rollouts of 200 steps
def test_the_identifiability_table_has_a_row_per_setting_with_every_measure():
    from isli.evaluate.diagnose import main, table

    # the prober spawns 1 m ahead of a small flock that comes toward it, 10 s episodes; the boid leader turns
    # toward the prober's side less than the paper's, which in 10 s outruns every oracle in one episode of 4
    frame = table(4, ((4, 0.3, 0.3),), log=lambda *_: None,
                  env={"max_steps": 200, "prober_dist_min": 1.0, "prober_dist_max": 1.0, "leader_rule": "boid"})
    assert list(frame["setting"]) == ["C", "A"] and (frame["chance"] == 0.25).all()
    assert list(frame["leader_rule"]) == ["boid", "boid"]  # an --env override names itself in the row
    best = frame[["oracle_pursuit_accuracy", "oracle_station_accuracy", "oracle_intercept_accuracy"]].max(axis=1)
    assert frame["oracle_bound"].tolist() == best.tolist()  # the bound is the best oracle
    assert list(frame["r_p"]) == [0.15, 0.3] and frame["push_cap"].tolist() == [0.5, float("inf")]
    for col in ("oracle_pursuit_share", "oracle_station_accuracy", "motion_chaser_share", "passive_classifier_accuracy"):
        assert frame[col].between(0.0, 1.0).all(), col
    assert (frame["oracle_station_contact"] > 0).all()  # spawned 1 m ahead, an oracle always reaches the leader
    # ... and names it in all 4 episodes; the capped push keeps it on the leader (share 0.95 against 0.62 at set A)
    assert (frame["oracle_station_accuracy"] == 1.0).all()
    c, a = frame["oracle_station_share"]
    assert c >= 0.9 and c > a
    with pytest.raises(SystemExit):
        main(["--episodes", "1"])


def test_seed_spread_clips_its_interval_to_where_an_accuracy_can_be():
    """Seeds at 0.9, 0.3, 0.9: mean 0.7, s.d. sqrt(0.12), t_{0.975, 2} x s.d. / sqrt 3 = 0.861 either side, so the
    raw interval [-0.16, 1.56] is reported as [0, 1]."""
    from isli.report.seeds import seed_spread

    rows = pd.DataFrame({"experiment": "e", "estimator_mode": "recursive", "variant": "", "prober": "learned",
                         "env_setting": "isli", "control_hz": 20.0, "recipe": "r", "source_run": ["a", "b", "b"],
                         "seed": [0, 0, 1], "episodes": 100, "accuracy": [0.9, 0.3, 0.9], "argmax_q": 0.5, "chance": 0.1,
                         "ece": 0.05, "eval_run": "x"})
    row = seed_spread(rows).iloc[0]
    assert row["accuracy_mean"] == pytest.approx(0.7) and row["accuracy_sd"] == pytest.approx(math.sqrt(0.12))
    assert 4.302652729911275 * math.sqrt(0.12) / math.sqrt(3) > 0.7  # the raw interval does pass both ends
    assert (row["ci_low"], row["ci_high"]) == (0.0, 1.0)


def test_each_identification_row_stands_beside_its_oracle_bound_and_the_passive_classifier():
    rows = [("learned", "isli", 0.70), ("oracle_station", "isli", 0.96), ("oracle_intercept", "isli", 0.98),
            ("motion_classifier", "isli", 0.99), ("learned", "set_a", 0.50), ("oracle_station", "set_a", 0.79)]
    head = pd.DataFrame([{"experiment": "confidence_n19", "variant": "", "estimator_mode": "recursive", "prober": p,
                          "env_setting": s, "control_hz": 20.0, "episodes": 10, "accuracy": a, "ci_low": a - 0.1,
                          "ci_high": a + 0.1, "chance": 1 / 19, "argmax_q": a, "leader_share": 0.5,
                          "paper_accuracy": 0.758 if p == "learned" else None, "ece": 0.1, "mean_confidence": 0.9,
                          "identified_fraction": 0.5, "median_time_to_id_s": 10.0, "mean_return": 1.0,
                          "other_posterior": f"snapshot {a:.0%}", "eval_run": "confidence_n19-x"} for p, s, a in rows])
    table = headline_markdown(head).splitlines()
    cells = [[c.strip() for c in line.split("|")[1:-1]] for line in table]
    col = {name: i for i, name in enumerate(cells[0])}
    learned_c, learned_a = cells[2], cells[6]
    assert [learned_c[col[k]] for k in ("chance", "oracle bound", "passive classifier", "paper")] == \
        ["5.3%", "98.0%", "99.0%", "75.8%"]  # the bound is the best oracle of the setting (interception here)
    assert [learned_a[col[k]] for k in ("oracle bound", "passive classifier", "paper")] == ["79.0%", "–", "75.8%"]
    assert learned_c[col["other posterior, same episodes"]] == "snapshot 70%"  # the second posterior, beside


def test_train_runs_of_different_recipes_are_never_pooled_as_seeds(tmp_path):
    """Without the arch sweep the table falls back to every train run: one row per recipe, each over its own seeds
    (entropy 0.01: finals 9 and 19, mean 14; entropy 0.05: final 100), not one TGR row of three seeds."""
    root, out = tmp_path / "outputs", tmp_path / "results"
    _train_run(root, "tgr", [list(range(10)), [10 + u for u in range(10)]], name="a", sweep=None,
               config={"ppo": {"ent_coef": 0.01}})
    _train_run(root, "tgr", [[100.0] * 10], name="b", sweep=None, config={"ppo": {"ent_coef": 0.05}})
    report.build(root, out, log=lambda *_: None)
    arch = pd.read_csv(out / "arch_comparison.csv").set_index("recipe")
    assert len(arch) == 2 and set(arch["arch"]) == {"tgr"}, arch
    rows = {label.split("ent_coef=")[1][:4]: row for label, row in arch.iterrows()}
    assert rows["0.01"]["seeds"] == 2 and rows["0.01"]["final_return_mean"] == pytest.approx(14.0)
    assert rows["0.05"]["seeds"] == 1 and rows["0.05"]["final_return_mean"] == pytest.approx(100.0)


def test_a_recipe_trained_as_one_run_per_seed_sums_its_runs_wall_time(tmp_path):
    """The arch sweep trains each seed as its own run: the recipe's row pools them as seeds, its wall time is the
    sum of the runs' (10 s each: 20 s) and its rate every seed's steps over that (2 x 1000 / 20 = 100 per s)."""
    root, out = tmp_path / "outputs", tmp_path / "results"
    for seed in (0, 1):
        _train_run(root, "ds", [[float(seed)] * 10], name=f"s{seed}", sweep=None, config={"seed": seed})
    report.build(root, out, log=lambda *_: None)
    arch = pd.read_csv(out / "arch_comparison.csv")
    assert len(arch) == 1, arch
    row = arch.iloc[0]
    assert row["seeds"] == 2 and row["final_return_mean"] == pytest.approx(0.5)
    assert row["wall_time_s"] == pytest.approx(20.0) and row["env_steps_per_s_all_seeds"] == pytest.approx(100.0)
    assert set(row["run_id"].split()) == {"ds-s0", "ds-s1"}


def test_a_run_that_has_not_completed_is_left_out_of_the_comparison_and_named(tmp_path):
    """Its last tenth is not a final return yet: the ds row is its completed seed alone, and the page names the other."""
    root, out = tmp_path / "outputs", tmp_path / "results"
    _train_run(root, "ds", [[4.0] * 10], name="s0", sweep=None, config={"seed": 0})
    _train_run(root, "ds", [[-50.0] * 10], name="s1", sweep=None, config={"seed": 1}, status="interrupted")
    _train_run(root, "tgr", [[1.0] * 10], name="s0", sweep=None, config={"seed": 0, "arch": {"name": "tgr"}})
    report.build(root, out, log=lambda *_: None)
    arch = pd.read_csv(out / "arch_comparison.csv").set_index("arch")
    assert arch.loc["ds", "seeds"] == 1 and arch.loc["ds", "final_return_mean"] == pytest.approx(4.0)
    assert "Left out, not completed: ds-s1." in (out / "RESULTS.md").read_text()


def test_a_shipped_record_finds_its_source_runs_recipe_from_a_path_relative_to_its_root(tmp_path, monkeypatch):
    """isli.runs.ship stores the evaluated run relative to the record's root: the seed table groups by that run's
    recipe hash and encoder from any working directory, and names the run id where its folder is not there."""
    from isli.report.seeds import _recipe
    from isli.runs.record import recipe_hash

    root = tmp_path / "trained" / "long_budget"
    config = {"seed": 2, "ppo": {"lr": 0.001}, "arch": {"name": "tgr"}}
    RunRecord(root / "runs" / "tgr-a").write_config(config)
    record = root / "evals" / "confidence_n19-x"
    monkeypatch.chdir(tmp_path.parent)  # not the repository root, not the record's root
    summary = {"source_path": "runs/tgr-a", "source_run": "tgr-a"}
    (root / "runs" / "tgr-a" / "summary.json").write_text("{}")
    assert _recipe(record, summary) == (recipe_hash(config)[:10], "tgr")
    assert _recipe(record, {"source_path": "runs/tgr-gone", "source_run": "tgr-gone"}) == ("run tgr-gone", "?")
