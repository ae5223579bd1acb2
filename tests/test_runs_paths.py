"""isli.runs.paths: a record stores a path inside its root relative to it, and a printed command names a path as the
user types it from where they stand."""
from __future__ import annotations

from pathlib import Path

from isli.runs.paths import portable_path, shown_path


def test_a_record_stores_paths_inside_its_root_relative_to_it(tmp_path):
    assert portable_path(tmp_path / "hydra" / "2026-12-17_x", tmp_path) == "hydra/2026-12-17_x"
    assert portable_path(tmp_path / "runs" / "r" / "run.log", tmp_path / "runs" / "r") == "run.log"
    assert portable_path("/elsewhere/run.log", tmp_path) == "/elsewhere/run.log"  # outside: kept as it is
    assert portable_path(None, tmp_path) is None


def test_a_path_is_shown_relative_to_the_working_directory_where_it_lies_below_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert shown_path(tmp_path / "trained" / "runs" / "tgr-x") == Path("trained/runs/tgr-x")
    assert shown_path("trained/evals") == Path("trained/evals")  # already as typed
    assert shown_path("/elsewhere/trained") == Path("/elsewhere/trained")
    assert portable_path(tmp_path / "trained" / "evals" / ".." / ".." / "trained" / "runs", tmp_path) == "trained/runs"
    assert shown_path("trained/evals/../runs") == Path("trained/runs")  # `..` normalised, not compared as text
