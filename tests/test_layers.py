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
