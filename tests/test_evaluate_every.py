"""`make evaluate` (isli.evaluate.every) says what the user is in for: the plan, the pace with what is left, the total."""
from __future__ import annotations

import subprocess

from pathlib import Path

import pytest

from conftest import compose_eval
from isli.evaluate.config import planned_work, typed_eval


def test_the_planned_work_of_an_experiment_by_hand():
    ev = typed_eval(compose_eval(["+experiment=confidence_n19", "run=x"]).eval)
    assert list(ev.probers) == ["learned", "oracle_station", "oracle_intercept", "motion_classifier"]
    assert list(ev.env_settings) == ["isli", "set_a"] and list(ev.num_agents) == [19] and list(ev.v_max) == [0.3]
    assert ev.episodes == 1000 and list(ev.estimator.fit_num_agents) == [6, 10, 15, 19] and ev.estimator.fit_episodes == 32
    # test: 4 rollout kinds (the classifier watches the passive prober) x 1 speed x 1000 episodes x (19 + 1) bodies
    # fit: 3 fitted probers x 1 speed x 32 episodes x (7 + 11 + 16 + 20) bodies; both in 2 settings, 10 steps each
    assert planned_work(ev, 10) == 2 * (4 * 1000 * 20 + 3 * 32 * 54) * 10


def test_make_evaluate_prints_its_plan_its_pace_and_the_total(monkeypatch, capsys, tmp_path):
    from isli.evaluate import every

    launched = []

    def fake_run(command, env=None):  # each experiment "runs" instantly and succeeds
        launched.append(command)
        return subprocess.CompletedProcess(command, 0)

    monkeypatch.setattr(every.subprocess, "run", fake_run)
    only = ["confidence_n19", "disconnection"]
    assert every.main(["--run", "trained/runs/tgr-a81e9c31f3", "--root", str(tmp_path), "--only", *only]) == 0
    out = capsys.readouterr().out
    steps = {"confidence_n19": 2000, "disconnection": 3600}  # 100 s episodes; the disconnection test's 180 s
    shares = {name: planned_work(typed_eval(compose_eval([f"+experiment={name}", "run=x"]).eval), steps[name])
              for name in only}
    total = sum(shares.values())
    assert (f"2 experiments, in this order (share of the simulated work): confidence_n19 "
            f"{shares['confidence_n19'] / total:.0%}, disconnection {shares['disconnection'] / total:.0%}") in out
    assert "1 of 2 experiments done in 0 min; " in out and "2 of 2 experiments done in 0 min; 100% done" in out
    assert "[evaluate_all] total: 0.0 min for 2 experiment(s)" in out
    assert [c[c.index("-m") + 2] for c in launched] == [f"+experiment={name}" for name in only]


def test_best_tgr_run_is_the_best_of_the_longest_trained(tmp_path):
    from isli.evaluate.every import best_tgr_run
    from isli.runs.record import RunRecord

    for run_id, arch, steps, ret, status in (("long-a", "tgr", 6_000_000, 5.0, "completed"),
                                             ("long-b", "tgr", 6_000_000, 7.0, "completed"),
                                             ("short", "tgr", 1_500_000, 50.0, "completed"),  # grid-search-sized
                                             ("ds", "ds", 6_000_000, 90.0, "completed"),
                                             ("longer", "tgr", 9_000_000, 99.0, "running")):
        RunRecord(tmp_path / "runs" / run_id).update_summary(run_id=run_id, job_type="train", arch=arch, status=status,
                                                             env_steps=steps, final_return=ret, created=1.0, preset="cpu")
    assert best_tgr_run(tmp_path)["run_id"] == "long-b"


def test_a_smoke_or_barely_trained_run_is_passed_over_and_the_line_says_why(tmp_path):
    from isli.evaluate.every import SelectionError, best_tgr_run, choose_run
    from isli.runs.record import RunRecord

    def run(root, run_id, steps, preset, ret=5.0):
        RunRecord(root / "runs" / run_id).update_summary(run_id=run_id, job_type="train", arch="tgr", preset=preset,
                                                         status="completed", env_steps=steps, final_return=ret,
                                                         created=1.0)

    mine, shipped = tmp_path / "outputs", tmp_path / "trained"
    run(mine, "tgr-smoke", 512, "smoke", ret=99.0)  # the README's first try: longest of nothing, highest return
    run(mine, "tgr-brief", 999_999, "cpu")
    run(shipped, "tgr-shipped", 6_000_000, "cpu")
    with pytest.raises(SelectionError) as err:
        best_tgr_run(mine)
    assert "tgr-smoke (preset smoke checks the code, it trains no prober)" in str(err.value)
    assert "tgr-brief (999,999 env steps, fewer than the 1,000,000" in str(err.value)
    path, message = choose_run(mine, shipped)
    assert path == str(shipped / "runs" / "tgr-shipped")
    assert "passed over: " in message and "tgr-smoke (preset smoke" in message
    assert "using the shipped prober: tgr-shipped" in message
    run(mine, "tgr-mine", 1_000_000, "cpu_n6")  # from the threshold on, the user's own run comes first
    assert choose_run(mine, shipped)[0] == str(mine / "runs" / "tgr-mine")
    run(mine, "tgr-mixed", 9_000_000, "cpu", ret=99.0)  # the longest, but trained over several flock speeds
    RunRecord(mine / "runs" / "tgr-mixed").write_config({"curriculum": {"v_max_mix": [0.23, 0.5]}})
    assert choose_run(mine, shipped)[0] == str(mine / "runs" / "tgr-mine")
    from isli.runs.best import passed_over
    from isli.runs.record import run_index

    assert ("tgr-mixed (trained over flock speeds [0.23, 0.5] (curriculum.v_max_mix), not at one speed as the paper's)"
            in passed_over(run_index(mine)))


def test_evaluate_all_picks_the_best_completed_tgr_run(trained, tmp_path):
    from isli.evaluate.every import EXPERIMENTS, QUICK, SelectionError, best_tgr_run, choose_run, main

    root, run_path = trained
    with pytest.raises(SelectionError, match="passed over: .*preset smoke"):  # the fixture run is a smoke run
        best_tgr_run(root)
    with pytest.raises(SelectionError, match="train one first"):
        best_tgr_run(tmp_path / "empty")
    assert main(["--root", str(tmp_path / "empty"), "--shipped-root", str(tmp_path / "none")]) == 2
    # a fresh clone: nothing under --root, so the shipped prober, and it says so
    from isli.runs.record import SHIPPED_ROOT

    with pytest.MonkeyPatch.context() as at:
        at.chdir(SHIPPED_ROOT.parent)  # from the checkout's root: a run= the user can copy as printed
        path, message = choose_run(tmp_path / "empty", SHIPPED_ROOT)
    best = best_tgr_run(SHIPPED_ROOT)
    shipped_at = Path(best["path"]).resolve().relative_to(SHIPPED_ROOT.parent)  # e.g. trained/runs/ID
    assert path == str(shipped_at) and path.startswith("trained/") and path.endswith(f"/runs/{best['run_id']}")
    assert message.endswith(f", {path})"), message
    assert (SHIPPED_ROOT.parent / path).resolve() == Path(best["path"]).resolve()
    assert "using the shipped prober" in message
    assert main(["--root", str(root), "--only", "nope"]) == 2
    assert set(QUICK) == set(EXPERIMENTS)


def test_the_best_tgr_run_is_the_one_that_targets_the_leader(tmp_path):
    from isli.evaluate.every import best_tgr_run
    from isli.runs.record import RunRecord

    for run_id, ret, share in (("tgr-high-return", -100.0, 0.006), ("tgr-targets", -230.0, 0.041),
                               ("tgr-shorter", 50.0, 0.9)):
        RunRecord(tmp_path / "runs" / run_id).update_summary(
            run_id=run_id, job_type="train", status="completed", arch="tgr", final_return=ret,
            final_leader_share=share, env_steps=1_500_000 if run_id == "tgr-shorter" else 6_000_000)
    assert best_tgr_run(tmp_path)["run_id"] == "tgr-targets"  # the longest-trained, then the leader share


def test_make_evaluate_takes_the_checkpoint_the_runs_own_selection_chose(monkeypatch, capsys, tmp_path):
    """A run that recorded a selection is evaluated at it: the criteria of its train.select_after first, then a
    zero-shot criterion recorded by hand; never `heldout` unless the run names it; `-- eval.checkpoint=...` wins."""
    import yaml

    from isli.evaluate import every
    from isli.runs.record import RunRecord

    def run_with(name, select_after, recorded):
        record = RunRecord(tmp_path / "runs" / name)
        record.update_summary(run_id=name, job_type="train", status="completed", arch="tgr")
        record.config_path.write_text(yaml.safe_dump({"train": {"select_after": select_after}}))
        record.selected_dir.mkdir()
        for criterion in recorded:
            (record.selected_dir / f"{criterion}.json").write_text("{}")
        return str(record.path)

    named = run_with("named", ["validation"], ["midway", "validation"])
    assert every.selected_checkpoint(named, tmp_path) == "validation"
    assert every.selected_checkpoint(run_with("by-hand", [], ["heldout", "midway"]), tmp_path) == "midway"
    assert every.selected_checkpoint(run_with("test-size-only", [], ["heldout"]), tmp_path) is None
    assert every.selected_checkpoint(run_with("named-heldout", ["heldout"], ["heldout"]), tmp_path) == "heldout"
    assert every.selected_checkpoint(run_with("not-yet", ["midway"], []), tmp_path) is None
    assert every.selected_checkpoint(str(tmp_path / "no-such-run"), tmp_path) is None

    launched = []
    monkeypatch.setattr(every.subprocess, "run",
                        lambda command, env=None: launched.append(command) or subprocess.CompletedProcess(command, 0))
    by_hand = str(tmp_path / "runs" / "by-hand")
    assert every.main(["--run", by_hand, "--root", str(tmp_path), "--only", "disconnection"]) == 0
    assert "eval.checkpoint=midway" in launched[-1]
    assert "the checkpoint its midway selection chose" in capsys.readouterr().out
    assert every.main(["--run", by_hand, "--root", str(tmp_path), "--only", "disconnection", "--",
                       "eval.checkpoint=last"]) == 0
    assert [o for o in launched[-1] if o.startswith("eval.checkpoint=")] == ["eval.checkpoint=last"]
