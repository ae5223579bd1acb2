"""Shared fixtures: compose the real Hydra config (shrunk to the smoke preset) and run the CLI."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from isli.config import register_configs, to_container
from isli.evaluate.config import register_eval_configs

ROOT = Path(__file__).resolve().parents[1]
# one compilation cache for the whole session (and for every CLI child): identical programs compile once
os.environ.setdefault("ISLI_JAX_CACHE", str(Path.home() / ".cache" / "isli" / "jax-tests"))
# every process of the session appends its compile requests and cache hits here (the summary's hit rate); the
# pytest-xdist workers inherit the folder that the process which started them made
WORKER = os.environ.get("PYTEST_XDIST_WORKER")
if WORKER is None:
    os.environ["ISLI_JAX_CACHE_STATS"] = os.path.join(tempfile.mkdtemp(prefix="isli-cache-stats-"), "use.jsonl")
STATS = Path(os.environ["ISLI_JAX_CACHE_STATS"])
CONF = ROOT / "conf"
register_configs()
register_eval_configs()
from isli.runs.jax_cache import enable_compilation_cache  # noqa: E402
from isli.runs.record import RunRecord, run_id_for  # noqa: E402

enable_compilation_cache()


E2E_FIXTURES = {"trained", "jax_cache"}  # the shared trained run and evaluation records
E2E_SIGNS = ("run_cli(", "subprocess.", "run_training(", "run_evaluation(", "chunk(", "make_train(", "select(",
             "@pytest.mark.slow")
"""What makes a test end to end: it uses a shared trained run, or its source launches a command, trains, evaluates
or selects checkpoints. Every other test is a unit test (`make test-fast` runs those alone)."""


def is_end_to_end(item) -> bool:
    import inspect

    if E2E_FIXTURES & set(getattr(item, "fixturenames", ())) or item.get_closest_marker("e2e"):
        return True
    try:
        source = inspect.getsource(item.function)
    except (OSError, TypeError, AttributeError):
        return False
    return any(sign in source for sign in E2E_SIGNS)


_COMPILE_BY_TEST: dict = {}  # test id -> (wall s, compile s in this process), from pytest_runtest_protocol


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Time each test (setup, call, teardown) and the compiling in it; CLI children inherit the test's name, so
    their compile seconds are credited to it too (isli.runs.jax_cache.TEST_ENV)."""
    import time

    from isli.runs.jax_cache import TEST_ENV, compile_seconds

    os.environ[TEST_ENV] = item.nodeid
    start, compiled = time.perf_counter(), compile_seconds()
    yield
    _COMPILE_BY_TEST[item.nodeid] = (time.perf_counter() - start, compile_seconds() - compiled)
    os.environ.pop(TEST_ENV, None)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session):
    """A worker's test timings and cache use go to the stats folder before it reports its end (before xdist's own
    hook), so the summary that the first process prints counts every worker."""
    if WORKER is not None:
        from isli.runs.jax_cache import write_cache_use

        (STATS.parent / f"tests-{WORKER}.json").write_text(json.dumps(_COMPILE_BY_TEST))
        write_cache_use()


def _tests_timed() -> dict:
    """{test id: (wall s, compile s in its worker)} over this process and every worker."""
    timed = dict(_COMPILE_BY_TEST)
    for part in sorted(STATS.parent.glob("tests-*.json")):
        timed.update({test: tuple(row) for test, row in json.loads(part.read_text()).items()})
    return timed


def pytest_terminal_summary(terminalreporter):
    """The persistent compilation cache's hit rate over the session's processes (isli.runs.jax_cache), the seconds
    spent compiling, and the tests that compile longest."""
    from isli.runs.jax_cache import cache_use

    use = cache_use(STATS)
    rate = f"{use.hits / use.requests:.0%}" if use.requests else "-"
    terminalreporter.write_line(f"JAX compilation cache ({os.environ['ISLI_JAX_CACHE']}): {use.hits} of {use.requests} "
                                f"compile requests answered from disk ({rate}) over {use.processes} processes")
    rows = [(test, wall, compiled + use.compile_s_by_test.get(test, 0.0))
            for test, (wall, compiled) in _tests_timed().items()]
    wall_total = sum(wall for _, wall, _ in rows)
    stages = ", ".join(f"{name.removesuffix('_duration').removesuffix('_sec')} {s:.0f} s"
                       for name, s in use.compile_s_by_stage.items())
    terminalreporter.write_line(f"compiling, all processes: {use.compile_s:.0f} s ({stages}), "
                                f"against {wall_total:.0f} s of tests")
    slowest = sorted(rows, key=lambda row: -row[2])[:15]
    if slowest and slowest[0][2] > 1.0:
        terminalreporter.write_line("the tests that compile longest: compile s / wall s (children included)")
        for test, wall, compiled in slowest:
            terminalreporter.write_line(f"  {compiled:7.1f} / {wall:7.1f}  {test}")


def pytest_collection_modifyitems(config, items):
    for item in items:
        item.add_marker(pytest.mark.e2e if is_end_to_end(item) else pytest.mark.unit)


def compose_train(overrides=(), return_hydra_config=False):
    """The composed `isli.train.cli` config for these overrides."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=return_hydra_config)


def compose_eval(overrides=(), return_hydra_config=False):
    """The composed `isli.evaluate.cli` config for these overrides."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("evaluate", overrides=list(overrides), return_hydra_config=return_hydra_config)


def cli_env(**extra: str) -> dict:
    """The environment of a command a test launches: CPU JAX, offline wandb, unbuffered output, this checkout."""
    env = dict(os.environ, JAX_PLATFORMS="cpu", WANDB_MODE="offline", WANDB_SILENT="true", PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return {**env, **extra}


def run_cli(module: str, *args: str, cwd: Path, timeout: float = 600, env_extra: dict | None = None):
    """Run `python -m module args` like a user would; returns the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=cli_env(**(env_extra or {})),
                          capture_output=True, text=True, timeout=timeout)


SMOKE = ("preset=smoke", "logger=none", "progress=false")


def smoke_record(root: Path, *overrides: str):
    """The record a DS smoke training under `root` (with `overrides`) writes: its id from the composed config."""
    cfg = compose_train(["+arch=ds", *SMOKE, f"output_root={root}", *overrides])
    return RunRecord(root / "runs" / run_id_for(to_container(cfg)))


def compose_typed(overrides=()):
    """The typed config (isli.config.typed: an IsliConfig) of these overrides, the form make_setup takes."""
    from isli.config import to_container, typed

    return typed(to_container(compose_train(overrides)))


@pytest.fixture
def smoke_cfg(tmp_path):
    """A shrunk, real typed config for TGR writing into tmp_path."""
    return compose_typed(["+arch=tgr", *SMOKE, f"output_root={tmp_path}"])


@pytest.fixture(scope="session")
def jax_cache(tmp_path_factory):
    """A compilation cache shared by the evaluation test modules."""
    from eval_fixtures import session_jax_cache

    return session_jax_cache(tmp_path_factory)


@pytest.fixture(scope="session")
def trained(tmp_path_factory):
    """(output_root, run folder): a completed 2-seed TGR run, shared by the eval test modules."""
    from eval_fixtures import session_trained

    return session_trained(tmp_path_factory)
