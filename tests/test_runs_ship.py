"""isli.runs.ship: a completed eval record copied into the shipped root names no folder of the machine that made it,
keeps the tables the figures read, and a record that is not a completed evaluation is refused in one line."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from isli.runs.record import RunRecord, run_index, source_folder
from isli.runs.ship import main, ship_record


def _eval_record(repo: Path, status="completed", job_type="eval", big_bytes=0) -> Path:
    """A record as `python -m isli.evaluate run=trained/runs/ID` leaves it in repo/outputs: paths absolute, the
    evaluated run in the shipped root repo/trained."""
    source = repo / "trained" / "runs" / "tgr-0000000000"
    source.mkdir(parents=True, exist_ok=True)
    RunRecord(source).update_summary(run_id=source.name, job_type="train", status="completed")
    folder = repo / "outputs" / "evals" / f"confidence_n19-{status}-{job_type}"
    folder.mkdir(parents=True)
    record = RunRecord(folder)
    record.write_config({"run": str(source), "source_run": source.name, "output_root": "outputs",
                         "eval": {"name": "confidence_n19"}})
    record.update_summary(run_id=folder.name, job_type=job_type, status=status, experiment="confidence_n19",
                          source_run=source.name, source_path=str(source),
                          overrides=f"+experiment=confidence_n19 run={source} output_root=outputs")
    pd.DataFrame({"episode": [0, 1], "correct": [True, False]}).to_parquet(folder / "episodes.parquet")
    (folder / "meta.json").write_text(json.dumps({"hide_time_s": 131.0}))
    (folder / "likelihood-learned-isli-ar1-seed0.npz").write_bytes(b"0" * 64)  # the estimator's fit: not shipped
    (folder / "run.log").write_text(f"log of {folder}\n")
    (folder / ".lock").write_text("123\n")
    if big_bytes:
        (folder / "posterior.parquet").write_bytes(b"0" * big_bytes)
    return folder


@pytest.fixture
def repo(tmp_path, monkeypatch) -> Path:
    (tmp_path / "repo").mkdir()
    monkeypatch.chdir(tmp_path / "repo")
    return tmp_path / "repo"


def _texts(folder: Path) -> str:
    return "".join(p.read_text() for p in folder.iterdir() if p.suffix in (".json", ".yaml"))


def test_a_shipped_record_keeps_its_tables_and_names_no_folder_of_its_machine(repo):
    folder = _eval_record(repo)

    copy, too_large = ship_record(folder, repo / "trained")

    assert copy == repo / "trained" / "evals" / folder.name and too_large == []
    assert sorted(p.name for p in copy.iterdir()) == ["config.yaml", "episodes.parquet", "meta.json", "summary.json"]
    assert str(repo) not in _texts(copy)
    summary = RunRecord(copy).read_summary()
    assert summary["source_path"] == "runs/tgr-0000000000"  # relative to the shipped root
    assert source_folder(copy, summary) == repo / "trained" / "runs" / "tgr-0000000000"
    assert "run=trained/runs/tgr-0000000000" in summary["overrides"].split()
    config = RunRecord(copy).read_config()
    assert config["run"] == "trained/runs/tgr-0000000000" and config["output_root"] == "trained"
    index = run_index(repo / "trained")
    assert sorted(zip(index["job_type"], index["status"])) == [("eval", "completed"), ("train", "completed")]
    pd.testing.assert_frame_equal(pd.read_parquet(copy / "episodes.parquet"),
                                  pd.read_parquet(folder / "episodes.parquet"))
    assert RunRecord(folder).read_summary()["source_path"] == str(repo / "trained" / "runs" / "tgr-0000000000")


def test_an_absolute_source_outside_the_shipped_root_is_kept_and_still_found(repo):
    folder = _eval_record(repo)
    copy, _ = ship_record(folder, repo / "elsewhere")
    summary = RunRecord(copy).read_summary()
    assert source_folder(copy, summary) == repo / "trained" / "runs" / "tgr-0000000000"


def test_a_table_over_the_size_limit_is_left_out_and_named(repo, capsys):
    folder = _eval_record(repo, big_bytes=2 * 2**20)
    assert main([str(folder), "--to", "trained", "--max-mb", "1"]) == 0
    out = capsys.readouterr().out.strip()
    assert out.count("\n") == 0 and "posterior.parquet (2.0 MB > --max-mb 1)" in out, out
    assert not (repo / "trained" / "evals" / folder.name / "posterior.parquet").exists()


def test_shipping_again_replaces_the_earlier_copy(repo):
    folder = _eval_record(repo)
    copy, _ = ship_record(folder, repo / "trained")
    (copy / "stale.csv").write_text("a\n1\n")
    ship_record(folder, repo / "trained")
    assert not (copy / "stale.csv").exists() and (copy / "episodes.parquet").is_file()
    assert [p.name for p in (repo / "trained" / "evals").iterdir()] == [folder.name]  # no staging folder left


@pytest.mark.parametrize("status, job_type, said", [("running", "eval", "status 'running'"),
                                                    ("completed", "train", "a train record")])
def test_a_record_that_is_not_a_completed_evaluation_is_refused_in_one_line(repo, capsys, status, job_type, said):
    good = _eval_record(repo)
    bad = _eval_record(repo, status=status, job_type=job_type)
    assert main([str(good), str(bad), "--to", "trained"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and said in err and str(bad) in err, err
    assert not (repo / "trained" / "evals").exists()  # checked before anything is copied


def test_a_folder_without_a_summary_and_a_bad_size_limit_are_refused_in_one_line(repo, capsys):
    assert main([str(repo / "nothing"), "--to", "trained"]) == 2
    assert "no summary.json" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main([str(_eval_record(repo)), "--max-mb", "0"])
    assert stop.value.code == 2 and "--max-mb 0.0: must be a size in MB above 0" in capsys.readouterr().err
    assert not (repo / "trained" / "evals").exists()


def test_a_shipped_record_shipped_again_keeps_its_relative_paths(repo):
    """Shipping a copy (its source already relative to the shipped root) onto itself or elsewhere in the repo."""
    copy, _ = ship_record(_eval_record(repo), repo / "trained")
    again, _ = ship_record(copy, repo / "trained")
    summary, config = RunRecord(again).read_summary(), RunRecord(again).read_config()
    assert summary["source_path"] == "runs/tgr-0000000000" and config["run"] == "trained/runs/tgr-0000000000"
    assert source_folder(again, summary) == repo / "trained" / "runs" / "tgr-0000000000"
    assert sorted(p.name for p in (repo / "trained" / "evals").iterdir()) == [again.name]


def test_the_record_files_ship_whatever_the_size_limit(repo, capsys):
    folder = _eval_record(repo)
    assert main([str(folder), "--to", "trained", "--max-mb", "0.000001"]) == 0
    copy = repo / "trained" / "evals" / folder.name
    assert RunRecord(copy).read_summary()["status"] == "completed" and RunRecord(copy).read_config()["eval"]
    out = capsys.readouterr().out
    assert "episodes.parquet (" in out and "summary.json" not in out and "config.yaml" not in out, out


def test_a_link_is_left_out_and_named(repo, capsys):
    folder = _eval_record(repo)
    (folder / "notes.md").symlink_to(repo / "outside.md")  # dangling: its target was never written
    (folder / "host.json").symlink_to(folder / "meta.json")
    assert main([str(folder), "--to", "trained"]) == 0
    out = capsys.readouterr().out
    assert "host.json (a link or not a file)" in out and "notes.md (a link or not a file)" in out, out
    assert not {"notes.md", "host.json"} & {p.name for p in (repo / "trained" / "evals" / folder.name).iterdir()}


@pytest.mark.parametrize("config_text, said", [(None, "config.yaml does not read (FileNotFoundError)"),
                                               ("run: [unclosed\n", "config.yaml does not read"),
                                               ("", "config.yaml holds NoneType, not a mapping")])
def test_a_record_whose_config_does_not_read_is_refused_in_one_line(repo, capsys, config_text, said):
    folder = _eval_record(repo)
    if config_text is None:
        (folder / "config.yaml").unlink()
    else:
        (folder / "config.yaml").write_text(config_text)
    assert main([str(folder), "--to", "trained"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and said in err and str(folder) in err, err
    assert not (repo / "trained" / "evals").exists()


def test_a_bad_target_a_path_like_run_id_and_an_id_given_twice_are_refused_in_one_line(repo, capsys):
    folder = _eval_record(repo)
    (repo / "afile").write_text("")
    assert main([str(folder), "--to", "afile"]) == 2
    assert "--to afile: afile is a file" in capsys.readouterr().err
    assert main([str(folder), str(folder), "--to", "trained"]) == 2
    assert f"run id {folder.name} given more than once" in capsys.readouterr().err
    RunRecord(folder).update_summary(run_id="../../escaped")
    assert main([str(folder), "--to", "trained"]) == 2
    assert "run_id '../../escaped' is not a plain folder name" in capsys.readouterr().err
    assert not (repo / "trained" / "evals").exists() and not (repo / "escaped").exists()


def test_a_write_that_fails_keeps_the_earlier_copy_and_leaves_no_staging(repo, capsys, monkeypatch):
    import shutil

    folder = _eval_record(repo)
    copy, _ = ship_record(folder, repo / "trained")
    real_copy2 = shutil.copy2

    def full_disk(src, dst, *args, **kwargs):
        if Path(src).name == "episodes.parquet":
            raise OSError(28, "No space left on device")
        return real_copy2(src, dst, *args, **kwargs)

    monkeypatch.setattr(shutil, "copy2", full_disk)
    assert main([str(folder), "--to", "trained"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "No space left on device" in err, err
    assert sorted(p.name for p in (repo / "trained" / "evals").iterdir()) == [copy.name]  # no staging, no aside
    assert (copy / "episodes.parquet").is_file() and RunRecord(copy).read_summary()["status"] == "completed"


def test_a_record_that_names_its_run_as_typed_from_the_repository_ships_portable(repo, capsys):
    """An earlier evaluation stored `run=trained/runs/ID` as typed (relative to the repository root, not to its
    own root outputs/): the run is found there, and its copy names it relative to the shipped root."""
    folder = _eval_record(repo)
    RunRecord(folder).update_summary(source_path="trained/runs/tgr-0000000000",
                                     overrides="+experiment=confidence_n19 run=trained/runs/tgr-0000000000 "
                                               "output_root=outputs")
    assert source_folder(folder, RunRecord(folder).read_summary()) == repo / "trained" / "runs" / "tgr-0000000000"
    assert main([f"outputs/evals/{folder.name}", "--to", "trained"]) == 0
    assert "outside" not in capsys.readouterr().out
    copy = RunRecord(repo / "trained" / "evals" / folder.name)
    summary = copy.read_summary()
    assert summary["source_path"] == "runs/tgr-0000000000"
    assert summary["overrides"].split()[1:] == ["run=trained/runs/tgr-0000000000", "output_root=trained"]
    assert copy.read_config()["run"] == "trained/runs/tgr-0000000000"


def test_shipping_from_a_subfolder_with_relative_paths_names_the_same_folders(repo, monkeypatch):
    copy, _ = ship_record(_eval_record(repo), repo / "trained")
    monkeypatch.chdir(repo / "trained" / "evals")
    assert main([copy.name, "--to", ".."]) == 0
    summary, config = RunRecord(copy).read_summary(), RunRecord(copy).read_config()
    assert summary["source_path"] == "runs/tgr-0000000000"
    assert config["run"] == "trained/runs/tgr-0000000000" and config["output_root"] == "trained"


def test_a_summary_without_its_source_takes_the_run_from_the_config(repo):
    folder = _eval_record(repo)
    summary = json.loads((folder / "summary.json").read_text())
    del summary["source_path"]
    (folder / "summary.json").write_text(json.dumps(summary))
    copy, _ = ship_record(folder, repo / "trained")
    assert str(repo) not in _texts(copy)
    assert RunRecord(copy).read_summary()["source_path"] == "runs/tgr-0000000000"


def test_a_replace_that_fails_puts_the_earlier_copy_back_and_removes_only_what_it_made(repo, capsys, monkeypatch):
    import shutil

    folder = _eval_record(repo)
    copy, _ = ship_record(folder, repo / "trained")
    real_rename = Path.rename

    def refused(self, target):
        if self.name.endswith(".shipping"):
            raise OSError(5, "Input/output error")
        return real_rename(self, target)

    monkeypatch.setattr(Path, "rename", refused)
    assert main([str(folder), "--to", "trained"]) == 1
    assert "Input/output error" in capsys.readouterr().err
    assert [p.name for p in (repo / "trained" / "evals").iterdir()] == [copy.name]
    assert RunRecord(copy).read_summary()["status"] == "completed"
    monkeypatch.undo()
    monkeypatch.chdir(repo)

    def full_disk(src, dst, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(shutil, "copy2", full_disk)
    assert main([str(folder), "--to", "new/root"]) == 1
    assert not (repo / "new").exists()  # the folders it made are gone again


def test_a_record_file_that_does_not_read_or_is_a_link_and_a_target_under_a_file_are_refused(repo, capsys):
    folder = _eval_record(repo)
    (repo / "afile").write_text("")
    assert main([str(folder), "--to", "afile/sub"]) == 2
    assert "is a file" in capsys.readouterr().err
    (folder / "config.yaml").write_bytes(b"\xff\xfe")
    assert main([str(folder), "--to", "trained"]) == 2
    assert "config.yaml does not read (UnicodeDecodeError)" in capsys.readouterr().err
    (folder / "config.yaml").unlink()
    (folder / "config.yaml").symlink_to(repo / "afile")
    assert main([str(folder), "--to", "trained"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "config.yaml is a link" in err, err
    assert not (repo / "trained" / "evals").exists()
