"""A default lives once, in the schema: no YAML file under conf/ restates a schema default (issue 14).

The schemas are isli/config.py (training: IsliConfig, with the env's EnvConfig derived from EnvParams) and
isli/evaluate/schema.py (EvaluateConfig). A file states a key only to change it; the few exceptions below
set a value that another file of the same composition may have changed, and say so.
"""
from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from isli import CONF_DIR
from isli.config import IsliConfig
from isli.evaluate.schema import EvaluateConfig, env_overlay

RESTATED_ON_PURPOSE = {
    # every preset names itself, the default one too: the run record and the figures read the name
    ("preset/cpu.yaml", "preset_name"),
    ("recipe/paper.yaml", "recipe_name"),  # and every recipe, the paper's too
    # the paper's training point whatever preset it is composed with (preset=cpu_n6 trains at N = 6)
    ("experiment/paper_train.yaml", "env.num_agents"),
    ("experiment/paper_train.yaml", "env.v_max"),
}


def _leaves(node: dict, prefix: tuple = ()):
    for key, value in node.items():
        if isinstance(value, dict) and value:
            yield from _leaves(value, prefix + (key,))
        else:
            yield prefix + (key,), value


def _schema_value(schema: dict, path: tuple):
    node = schema
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return KeyError
        node = node[key]
    return node


def _restated(path: Path, root: Path = Path(CONF_DIR)) -> list[str]:
    """The keys of one file of the conf tree `root` whose value is the schema's default at that place."""
    text = path.read_text()
    values = OmegaConf.to_container(OmegaConf.load(path))
    values.pop("defaults", None)
    values.pop("hydra", None)
    rel = path.relative_to(root)
    prefix = () if "@package _global_" in text or len(rel.parts) == 1 else (rel.parts[0],)
    is_eval = "eval" in values or rel.name == "evaluate.yaml"
    schema = OmegaConf.to_container(OmegaConf.structured(EvaluateConfig if is_eval else IsliConfig))
    found = []
    for key, value in _leaves(values):
        where = ".".join(prefix + key)
        if _schema_value(schema, prefix + key) == value and (str(rel), where) not in RESTATED_ON_PURPOSE:
            found.append(f"{rel}: {where} = {value!r}")
    return found


CONF_FILES = sorted(p for p in Path(CONF_DIR).rglob("*.yaml") if "hydra" not in p.relative_to(CONF_DIR).parts)


@pytest.mark.parametrize("path", CONF_FILES, ids=lambda p: str(p.relative_to(CONF_DIR)))
def test_no_conf_file_restates_a_schema_default(path):
    assert _restated(path) == []


def test_the_detector_finds_a_restated_default(tmp_path):
    """The check above can fail: a group file that repeats the schema's lr is caught, a changed value is not."""
    probe = tmp_path / "ppo" / "probe.yaml"
    probe.parent.mkdir()
    probe.write_text("defaults:\n  - /schema_ppo@_here_\n  - _self_\nlr: 3.0e-4\nnum_steps: 64\n")
    assert _restated(probe, tmp_path) == ["ppo/probe.yaml: ppo.lr = 0.0003"]


def test_the_env_settings_of_the_evaluation_are_the_env_groups_overlays():
    """set_a and set B have one home each, conf/env/<overlay>.yaml, for training and evaluation alike."""
    settings = EvaluateConfig().eval.settings
    assert settings["set_a"] == env_overlay("isli_set_a") == {"r_p": 0.3, "push_cap": None}
    assert settings["isli_strong_leader"] == env_overlay("isli_strong_leader") == {"w_L": 25.0, "K_La": 0.0}


RETRAINING = "long_budget/runs/tgr-24aeb92581"
"""Seed 0 of `make train`'s recipe on the paper's episode ending and leader law, trained to its end (5859 updates,
24M env steps) with `python -m isli.train +arch=tgr seed=0 env.nrp_scale=1.0 ppo.total_timesteps=24000000
train.heldout_every_updates=100 train.keep_every_updates=500 "train.select_after=[]" output_root=trained/long_budget`
(its recipe before the cpu preset took those values; train.* is not part of a run's identity)."""


def test_make_train_composes_the_recipe_of_the_shipped_run():
    """`make train` (+arch=tgr at the cpu preset) is the recipe of the committed run in trained/: the same config hash
    but for the seed keys, so the README's figures describe what a fresh clone trains, and the run resumes."""
    from conftest import compose_train
    from isli.config import to_container
    from isli.runs.record import SHIPPED_ROOT, RunRecord, index_row, recipe_hash

    shipped = RunRecord(SHIPPED_ROOT / RETRAINING)
    assert index_row(shipped)["status"] in ("completed", "interrupted")  # its process is gone: resumable
    assert recipe_hash(shipped.read_config()) == recipe_hash(to_container(compose_train(["+arch=tgr"])))
    assert shipped.saved_steps(), "no checkpoint to resume from"


def test_a_fresh_clone_evaluates_a_run_of_the_recipe_make_train_trains():
    """With nothing under outputs/, `make evaluate` and `make figures` take the best TGR run of trained/ (the one
    rule, best_train_run); every other committed run (earlier aids, the former env, the v 0.5 option) must leave
    that choice on a seed of the recipe `make train` composes: the same config hash but for the seed keys."""
    from conftest import compose_train
    from isli.config import to_container
    from isli.evaluate.every import best_tgr_run
    from isli.runs.record import SHIPPED_ROOT, RunRecord, recipe_hash

    chosen = RunRecord(SHIPPED_ROOT / best_tgr_run(SHIPPED_ROOT)["path"])
    assert recipe_hash(chosen.read_config()) == recipe_hash(to_container(compose_train(["+arch=tgr"])))


def test_the_committed_run_records_name_no_folder_of_the_machine_that_made_them():
    """Shipped records are portable: every path a summary stores (hydra_dir, overrides' output_root, logs) is
    relative to the repository or to the record's root."""
    import json

    from conftest import ROOT

    absolute = []
    for path in sorted((ROOT / "trained").glob("**/runs/*/summary.json")) + sorted(ROOT.glob("bench/**/summary.json")):
        for key, value in json.loads(path.read_text()).items():
            words = str(value).replace("=", " ").split() if isinstance(value, str) else []
            absolute += [f"{path.relative_to(ROOT)}: {key}" for w in words if w.startswith("/")]
    # each run's config (its output_root) and orbax's commit markers of every checkpoint step
    for pattern in ("**/runs/*/config.yaml", "**/runs/*/checkpoints/**/commit_success.txt"):
        for path in sorted((ROOT / "trained").glob(pattern)) + sorted((ROOT / "bench").glob(pattern)):
            absolute += [f"{path.relative_to(ROOT)}: {line.strip()}" for line in path.read_text().splitlines()
                         if line.split(":", 1)[-1].split()[-1:] and line.split()[-1].startswith("/")]
    assert absolute == []
