"""The layering contract of pyproject.toml holds, and it breaks on an upward import (so it can fail)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import ROOT

LINT = Path(sys.executable).with_name("lint-imports")


def _lint(tree: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([str(LINT), "--config", str(tree / "pyproject.toml"), "--no-cache"], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_layers_are_kept_and_an_upward_import_breaks_them(tmp_path):
    tree = tmp_path / "tree"
    shutil.copytree(ROOT / "isli", tree / "isli", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tree / "pyproject.toml")
    kept = _lint(tree)
    assert kept.returncode == 0 and "1 kept, 0 broken" in kept.stdout, kept.stdout[-3000:]
    params = tree / "isli" / "env" / "params.py"
    params.write_text(params.read_text() + "\n\ndef _upward():\n    import isli.evaluate.cli  # the env reaching up\n")
    broken = _lint(tree)
    assert broken.returncode != 0 and "0 kept, 1 broken" in broken.stdout
    assert "isli.env.params -> isli.evaluate.cli" in broken.stdout


def test_every_module_of_the_package_has_a_layer():
    """A module missing from the contract would be checked by nothing: each top-level module has a layer."""
    import tomllib

    layers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
    listed = {name.strip() for layer in layers for name in layer.split("|")}
    package = ROOT / "isli"
    modules = {f"isli.{p.stem}" for p in package.glob("*.py") if p.stem != "__init__"}
    modules |= {f"isli.{p.parent.name}" for p in package.glob("*/__init__.py")}
    assert modules - listed == set() and listed - modules == set()


def _loop_members() -> set[str]:
    """The methods of isli.evaluate.loop.Evaluation and the attributes it sets on itself."""
    import ast

    tree = ast.parse((ROOT / "isli" / "evaluate" / "loop.py").read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Evaluation")
    members = {n.name for n in cls.body if isinstance(n, ast.FunctionDef)}
    for node in ast.walk(cls):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "self":
            members.add(node.attr)
    return members


def calls_into_the_loop(source: str, members: set[str]) -> list[str]:
    """Where `source` reaches into an Evaluation: a parameter named `evaluation`, an import of the loop, a call of
    one of its methods on an object (x.rollouts(...)), or a private attribute of it (x._liks). Imports cannot see a
    callback handed down as an object, so this reads the call sites."""
    import ast

    methods = {m for m in members if not m.startswith("__")}
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.arg) and node.arg == "evaluation":
            found.append(f"{node.lineno}: a parameter named evaluation")
        elif isinstance(node, ast.ImportFrom) and node.module == "isli.evaluate.loop":
            found.append(f"{node.lineno}: imports isli.evaluate.loop")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in methods \
                and isinstance(node.func.value, ast.Name) and node.func.value.id != "self":
            found.append(f"{node.lineno}: calls {node.func.value.id}.{node.func.attr}()")
        elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__") \
                and node.attr in members:
            found.append(f"{node.lineno}: reads .{node.attr}")
    return found


def test_no_module_below_the_evaluation_loop_calls_back_into_it():
    """The loop owns its caches and hands functions down (calibration, recording): the modules it uses never reach
    back into an Evaluation, which the import contract cannot see. The check finds the former cut-out's calls."""
    import ast

    members = _loop_members()
    loop = ast.parse((ROOT / "isli" / "evaluate" / "loop.py").read_text())
    below = {alias.name for n in ast.walk(loop) if isinstance(n, ast.ImportFrom) and n.module == "isli.evaluate"
             for alias in n.names}
    below |= {n.module.rsplit(".", 1)[-1] for n in ast.walk(loop)
              if isinstance(n, ast.ImportFrom) and (n.module or "").startswith("isli.evaluate.")}
    assert {"calibration", "recording", "scoring", "rollout"} <= below
    found = {name: calls_into_the_loop((ROOT / "isli" / "evaluate" / f"{name}.py").read_text(), members)
             for name in sorted(below)}
    assert {name: hits for name, hits in found.items() if hits} == {}
    former = ("def likelihoods(evaluation, kind):\n    if kind in evaluation._liks:\n        return evaluation._liks[kind]\n"
              "    ro, *_ = evaluation.rollouts(kind, 'isli', 8)\n")
    assert sorted(calls_into_the_loop(former, members)) == ["1: a parameter named evaluation", "2: reads ._liks",
                                                            "3: reads ._liks", "4: calls evaluation.rollouts()"]


def env_steps_in(source: str) -> list[str]:
    """The lines of `source` that name the env's step functions (a call, or a function handed to vmap or scan)."""
    import ast

    return [f"{node.lineno}: {node.attr}" for node in ast.walk(ast.parse(source))
            if isinstance(node, ast.Attribute) and node.attr in ("step", "step_env")
            and isinstance(node.value, ast.Name) and node.value.id in ("isli_env", "env")]


def test_the_env_is_stepped_by_one_rollout_and_the_training_update_only():
    """Every rollout of a prober (evaluation, held-out probe, checkpoint selection) is isli/probers/program.py's
    and training's is the PPO update's: no third loop over env steps. The check finds the former held-out scan."""
    stepping = {str(path.relative_to(ROOT)): hits for path in sorted((ROOT / "isli").glob("**/*.py"))
                if "isli/env/" not in path.as_posix() and (hits := env_steps_in(path.read_text()))}
    assert sorted(stepping) == ["isli/probers/program.py", "isli/train/ppo.py"]
    former = ("def body(c, k):\n    carry, action = policy.act(params, carry, obs, first, step_keys)\n"
              "    obs, state, _, done, info = jax.vmap(isli_env.step_env, in_axes=(0, 0, 0, None))(\n"
              "        step_keys, state, action, env_params)\n")
    assert env_steps_in(former) == ["3: step_env"]
