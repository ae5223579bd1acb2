"""One exit-code convention for the whole CLI (isli.runs.exit_codes, docs/usage.md "Exit codes"), help that describes
the program, and the slurm path run here through submitit's local executor."""
from __future__ import annotations

import json

import pytest

from conftest import ROOT, SMOKE, run_cli
from isli.runs.exit_codes import ExitCode
from isli.runs.record import run_index

pytestmark = pytest.mark.e2e  # the tier of this file: most of its tests launch commands or evaluate end to end

SHIPPED = ROOT / "trained" / "runs" / "tgr-a81e9c31f3"


@pytest.mark.parametrize("module,needles", [
    ("isli.train", ["python -m isli.train +arch=NAME", "preset=cpu|cpu_n6|smoke|paper", "env=isli|isli_set_a",
                    "--wait", "Exit codes: 0 done", "preset: cpu, cpu_n6, paper, smoke"]),
    ("isli.evaluate", ["python -m isli.evaluate run=RUN", "+experiment=confidence_n19", "oracle bound",
                       "Exit codes: 0 done"]),
])
def test_help_describes_the_program(tmp_path, module, needles):
    result = run_cli(module, "--help", cwd=tmp_path, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    for needle in needles:
        assert needle in result.stdout, needle
    assert "base_" not in result.stdout and "schema_" not in result.stdout  # the schemas are no choices
    if module == "isli.evaluate":  # the training groups (preset, sweep, ...) are no options of an evaluation
        assert "preset:" not in result.stdout and "sweep:" not in result.stdout


@pytest.mark.parametrize("module,args,code", [
    ("isli.train", ["+arch=no_such_arch"], ExitCode.USAGE),  # Hydra composition error: exit 2, not Hydra's 1
    ("isli.train", ["+arch=schema_arch"], ExitCode.USAGE),  # the schema every arch file extends is no arch
    ("isli.train", ["+arch=ds", *SMOKE, "+ppo.lrr=1"], ExitCode.USAGE),  # an appended key the schema lacks
    ("isli.evaluate", [f"run={SHIPPED}", "+eval.estimator.nope=1"], ExitCode.USAGE),  # it once evaluated anyway
    ("isli.train", ["+arch=ds", "no_such_key=1"], ExitCode.USAGE),
    ("isli.train", ["+arch=ds", *SMOKE, "num_seeds=0"], ExitCode.USAGE),
    ("isli.train", ["+arch=ds", *SMOKE, "env.v_max=0"], ExitCode.USAGE),
    ("isli.evaluate", ["+experiment=no_such_experiment", "run=x"], ExitCode.USAGE),
    ("isli.evaluate", ["run=no_such_run"], ExitCode.USAGE),
    ("isli.runs", ["--status", "bogus"], ExitCode.USAGE),
    ("isli.train", ["--job"], ExitCode.USAGE),  # a fresh-process job needs its config file
    ("isli.evaluate", ["--job", "no_such_job.yaml"], ExitCode.USAGE),
    ("isli.train", ["+arch=ds", *SMOKE, "output_root=a_file/runs"], ExitCode.USAGE),
    ("isli.evaluate", ["run=x", "output_root=a_file/runs"], ExitCode.USAGE),
    ("isli.train", ["+arch=ds", *SMOKE, "env.num_agents=abc"], ExitCode.USAGE),  # Hydra's type error, in one line
    ("isli.evaluate", ["run=x", "eval.episodes=abc"], ExitCode.USAGE),
    ("isli.train", ["+arch=ds", *SMOKE, "ppo.lr=nan"], ExitCode.USAGE),  # nan passes every <= 0 check
    ("isli.train", ["+arch=ds", *SMOKE, "output_root="], ExitCode.USAGE),
    ("isli.evaluate", [f"run={SHIPPED}", "eval.estimator.grid_size=0"], ExitCode.USAGE),  # was a flat likelihood
    ("isli.evaluate", [f"run={SHIPPED}", "eval.estimator.feature=nope"], ExitCode.USAGE),
    ("isli.evaluate", [f"run={SHIPPED}", "eval.v_max=[0]"], ExitCode.USAGE),
])
def test_usage_and_config_errors_exit_2_in_one_line_and_write_nothing(tmp_path, module, args, code):
    (tmp_path / "a_file").write_text("not a folder")
    result = run_cli(module, *args, cwd=tmp_path, timeout=300)
    assert result.returncode == code, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    if "output_root=a_file/runs" in args:
        assert result.stderr.strip().count("\n") == 0 and "a_file is a file, not a folder" in result.stderr
    assert result.stderr.strip().count("\n") == 0 and result.stderr.startswith("error: "), result.stderr[-2000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]  # no outputs/, no Hydra log folder


def test_a_sweep_through_the_submitit_local_launcher_leaves_complete_records(tmp_path):
    """The slurm launcher's code path (submitit), on this machine: jobs run as local submitit processes."""
    result = run_cli("isli.train", "-m", "hydra/launcher=submitit_local", "+arch=ds", *SMOKE,
                     "ppo.total_timesteps=256", "seed=0,1", cwd=tmp_path, timeout=900)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    assert "2 of 2 jobs completed" in result.stdout
    index = run_index(tmp_path / "outputs")
    assert sorted(index["status"]) == ["completed", "completed"]
    basic = run_cli("isli.train", "+arch=ds", *SMOKE, "ppo.total_timesteps=256", "seed=2", cwd=tmp_path, timeout=600)
    assert basic.returncode == 0, basic.stderr[-3000:]
    summaries = {p.parent.name: json.loads(p.read_text()) for p in (tmp_path / "outputs" / "runs").glob("*/summary.json")}
    keys = [set(s) for s in summaries.values()]
    assert len(keys) == 3 and keys[0] == keys[1] == keys[2]  # as complete as the basic launcher's records
    for summary in summaries.values():
        assert summary["env_steps"] == 256 and summary["pid"] > 0 and summary["heartbeat"] > 0
    jobs = sorted((tmp_path / "outputs" / "hydra" / "multirun").glob("*/[0-9]/run.json"))
    assert len(jobs) == 2 and {json.loads(j.read_text())["run_id"] for j in jobs} <= set(summaries)


def test_hydra_errors_are_condensed_to_one_line_with_the_choices_by_name():
    from isli.runs.cli import condensed_hydra_error

    text = ("In 'config': Could not find 'arch/nope'\n\nAvailable options in 'arch':\n\tds\n\ttgr\n"
            "Config search path:\n\tprovider=hydra, path=pkg://hydra.conf\n\n"
            "Set the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace.\n")
    assert condensed_hydra_error(text) == "In 'config': Could not find 'arch/nope'; allowed: ds, tgr"
    typed = ("Error merging override env.num_agents=abc\nValue 'abc' of type 'str' could not be converted to Integer\n"
             "    full_key: env.num_agents\n    object_type=EnvConfig\n")
    assert condensed_hydra_error(typed) == ("Error merging override env.num_agents=abc; Value 'abc' of type 'str' "
                                            "could not be converted to Integer; full_key: env.num_agents")


def test_a_closed_event_loop_echo_after_a_failure_does_not_follow_the_one_line():
    import subprocess
    import sys

    script = """
import threading, time, sys
from isli.runs.cli import outcome
def fail():
    def echo():  # an orbax read left in flight, completing after its loop closed
        time.sleep(0.2)
        raise RuntimeError("Event loop is closed")
    def other():
        time.sleep(0.3)
        raise KeyError("kept")
    threading.Thread(target=echo).start()
    threading.Thread(target=other).start()
    raise ValueError("checkpoint 7 cannot be read")
code = outcome(fail)
time.sleep(0.6)
sys.exit(int(code))
"""
    result = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == ExitCode.USAGE
    assert result.stderr.startswith("error: checkpoint 7 cannot be read\n"), result.stderr
    assert "Event loop is closed" not in result.stderr
    assert "KeyError: 'kept'" in result.stderr  # any other exception is still reported


@pytest.mark.parametrize("module,args", [
    ("isli.train", ["+arch=ds", "ppo.num_minibatches=3"]), ("isli.train", ["+arch=ds", *SMOKE, "env.v_max=0"]),
    ("isli.train", ["+arch=tgr", "curriculum.r_p=-1"]), ("isli.evaluate", [f"run={SHIPPED}", "eval.v_max=[0]"]),
    ("isli.evaluate", [f"run={SHIPPED}", "eval.estimator.mode=nope"]),
])
def test_a_rejected_command_never_imports_jax(tmp_path, module, args):
    """A config error arrives in about a second (bench/rejected_command.py), before the numerical libraries load."""
    result = run_cli(module, *args, cwd=tmp_path, timeout=120, env_extra={"PYTHONPROFILEIMPORTTIME": "1"})
    assert result.returncode == ExitCode.USAGE
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith("error: "), lines[-1]
    imported = {line.rsplit("|", 1)[1].strip() for line in lines if line.startswith("import time:")}
    assert "hydra" in imported  # the profile was read
    assert not {"jax", "flax", "optax", "orbax", "pandas", "scipy"} & {name.split(".")[0] for name in imported}


def test_an_event_loop_collected_after_its_pipe_closed_is_kept_off_the_terminal(monkeypatch):
    """CI saw it once after a Ctrl-C: asyncio's BaseEventLoop.__del__ raising ValueError on a closed self-pipe."""
    import asyncio
    import sys
    import types

    from isli.runs import cli

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda args: seen.append(args))
    cli.drop_closed_loop_noise()

    def unraisable(obj, exc):
        return types.SimpleNamespace(exc_type=type(exc), exc_value=exc, exc_traceback=None, err_msg=None, object=obj)

    sys.unraisablehook(unraisable(asyncio.BaseEventLoop.__del__, ValueError("Invalid file descriptor: -1")))
    assert seen == []
    other = unraisable(asyncio.BaseEventLoop.close, ValueError("Invalid file descriptor: -1"))
    sys.unraisablehook(other)  # the same error from anywhere else is still reported
    assert seen == [other]
