"""`python -m isli.report.tables --references`: a learned-only record beside the oracle bound and the passive
classifier that another record measured on the same episodes, and never beside one measured on others."""
from __future__ import annotations

import pandas as pd
import pytest

from isli.report import tables as report
from isli.runs.record import RunRecord
from test_report_tables import _episodes, _eval_run

EVAL = {"env": {"max_steps": 2000}, "settings": {"isli": {}}, "seed": 0}


def _record(root, experiment, name, episodes, eval_node=EVAL):
    _eval_run(root, experiment, episodes, name=name)
    rec = RunRecord(root / "evals" / f"{experiment}-{name}")
    rec.write_config({"eval": {"name": experiment, "estimator": {"mode": "snapshot"}, **eval_node}})
    rec.write_table("episodes.parquet", episodes)


def _reference(root, name="ref", eval_node=EVAL, leaders_shift=0):
    """The same 40 episodes (leader 0) under an oracle (38 right: 95%), the motion classifier (40: 100%) and the
    learned prober; leaders_shift moves every leader, so the episodes are not the same ones."""
    parts = [_episodes(38, 40, prober="oracle_station"), _episodes(40, 40, prober="motion_classifier"),
             _episodes(20, 40)]
    episodes = pd.concat(parts, ignore_index=True).assign(leader=leaders_shift)
    _record(root, "confidence_n19", name, episodes, eval_node)


def _page_rows(out):
    lines = [line for line in (out / "RESULTS.md").read_text().splitlines() if line.startswith("|")]
    cells = [[c.strip() for c in line.split("|")[1:-1]] for line in lines]
    header = next(i for i, row in enumerate(cells) if "oracle bound" in row)
    col = {name: i for i, name in enumerate(cells[header])}
    return [{name: row[i] for name, i in col.items()} for row in cells[header + 2:] if len(row) == len(col)]


def test_a_learned_only_record_stands_beside_the_oracle_rows_measured_on_its_episodes(tmp_path):
    root, out = tmp_path / "outputs", tmp_path / "results"
    _record(root, "arch_comparison_n19", "enc", _episodes(30, 40))  # the learned prober alone: 75%
    _reference(root)
    args = ["--root", str(root), "--out", str(out), "--identification-only",
            "--evals", "arch_comparison_n19-enc", "--references", "confidence_n19-ref"]
    assert report.main(args) == 0
    rows = _page_rows(out)
    assert [(r["prober"], r["accuracy [95% CI]"][:5], r["oracle bound"], r["passive classifier"]) for r in rows] == \
        [("learned", "75.0%", "95.0%", "100.0%")]  # the reference's own rows give numbers and are not shown
    page = (out / "RESULTS.md").read_text()
    assert "of arch_comparison_n19-enc were measured on the same episodes in confidence_n19-ref" in page
    assert "--references confidence_n19-ref" in page
    csv = pd.read_csv(out / "identification.csv")
    borrowed = csv.dropna(subset=["measured_in"])
    assert sorted(borrowed["prober"]) == ["motion_classifier", "oracle_station"]
    assert set(borrowed["eval_run"]) == {"arch_comparison_n19-enc"} and set(borrowed["measured_in"]) == {
        "confidence_n19-ref"}


def test_a_reference_of_other_episodes_or_another_env_is_refused_in_one_line_with_nothing_written(tmp_path, capsys):
    root, out = tmp_path / "outputs", tmp_path / "results"
    _record(root, "arch_comparison_n19", "enc", _episodes(30, 40))
    _reference(root, "leaders", leaders_shift=3)  # same keys, other leaders: other episodes
    _reference(root, "seed", eval_node={**EVAL, "seed": 1})  # the same keys drawn from another eval seed's env
    for ref in ("confidence_n19-leaders", "confidence_n19-seed"):
        assert report.main(["--root", str(root), "--out", str(out), "--evals", "arch_comparison_n19-enc",
                            "--references", ref]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"--references {ref}: it measured none of the episodes of arch_comparison_n19-enc" \
            in err[0], err
    assert not out.exists()


def test_references_without_evals_is_a_usage_error(tmp_path, capsys):
    root = tmp_path / "outputs"
    _reference(root)
    with pytest.raises(SystemExit) as stop:
        report.main(["--root", str(root), "--references", "confidence_n19-ref"])
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(err) == 1 and "--references needs --evals" in err[0], err
