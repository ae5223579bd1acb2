"""The report's hint names the run `make evaluate` takes: the best TGR run, never an arch comparison's other encoder."""
from __future__ import annotations

from isli.evaluate.every import best_tgr_run
from isli.report.loaders import best_eval_command
from isli.runs.record import RunRecord, run_index


def _trained(root, arch, leader_share):
    RunRecord(root / "runs" / f"{arch}-x").update_summary(
        run_id=f"{arch}-x", job_type="train", arch=arch, status="completed", preset="cpu", env_steps=24_000_000,
        final_return=1.0, final_leader_share=leader_share, created=1.0)


def test_the_hint_names_the_best_tgr_run_though_another_encoder_ends_higher(tmp_path):
    _trained(tmp_path, "gat_ds_rn", 0.4)  # the best run by every measure, but not the prober make evaluate takes
    _trained(tmp_path, "tgr", 0.2)
    hint = best_eval_command(run_index(tmp_path), "confidence_n19")
    assert best_tgr_run(tmp_path)["run_id"] == "tgr-x"
    assert hint.endswith("(the best TGR run, tgr-x)") and "runs/tgr-x" in hint and "gat_ds_rn" not in hint, hint


def test_with_no_tgr_run_the_hint_falls_back_to_the_shipped_tgr_prober(tmp_path):
    _trained(tmp_path, "ds", 0.4)
    hint = best_eval_command(run_index(tmp_path), "confidence_n19")
    assert "(the shipped prober, tgr-" in hint and "ds-x" not in hint, hint
