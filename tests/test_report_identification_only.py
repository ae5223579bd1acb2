"""`python -m isli.report.tables --identification-only`: a page of eval records without the train runs' comparison."""
from __future__ import annotations

import pandas as pd
import pytest

from isli.report import tables as report
from test_report_tables import _episodes, _eval_run, _train_run


def test_identification_only_writes_the_eval_tables_without_the_train_runs_comparison(tmp_path):
    root, out = tmp_path / "outputs", tmp_path / "results"
    _train_run(root, "tgr", [list(range(10))] * 3)
    _eval_run(root, "confidence_n19", _episodes(30, 40), name="snap")
    assert report.main(["--root", str(root), "--out", str(out), "--identification-only",
                        "--evals", "confidence_n19-snap"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["RESULTS.md", "accuracy_by_point.csv", "identification.csv"]
    page = (out / "RESULTS.md").read_text()
    assert "--identification-only --evals confidence_n19-snap" in page and "Architecture comparison" not in page
    assert pd.read_csv(out / "identification.csv")["accuracy"].tolist() == [pytest.approx(0.75)]
    report.build(root, out, log=lambda *_: None, evals=["confidence_n19-snap"])  # without it: the comparison too
    assert (out / "arch_comparison.csv").is_file()


def test_identification_only_with_nothing_to_report_names_the_evaluation_not_the_training_sweep(tmp_path):
    root, out, said = tmp_path / "outputs", tmp_path / "results", []
    _train_run(root, "tgr", [list(range(10))] * 3)  # train runs alone: nothing an identification page reads
    assert report.build(root, out, log=said.append, identification_only=True) == []
    hint = [line for line in said if "nothing to report" in line]
    assert len(hint) == 1 and "make sweep-arch" not in hint[0] and "make generalize" in hint[0]
