"""isli.evaluate.source: a run named by an id that lives only among the runs committed with the repository is
pointed at by its path."""
from __future__ import annotations

import pytest

from conftest import ROOT


def test_a_run_id_committed_with_the_repository_is_pointed_at(tmp_path, monkeypatch):
    from isli.evaluate.source import EvalError, resolve_run

    monkeypatch.chdir(ROOT)
    with pytest.raises(EvalError, match=r"committed with the repository: run=trained/runs/tgr-a81e9c31f3$"):
        resolve_run("tgr-a81e9c31f3", tmp_path / "outputs")
    with pytest.raises(EvalError, match="neither a run folder nor a run id"):
        resolve_run("tgr-nowhere", tmp_path / "outputs")
