"""`make evaluate` (isli.evaluate.every) says what the user is in for: the plan, the pace with what is left, the total."""
from __future__ import annotations

import subprocess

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
