"""Configs: every conf/arch/*.yaml builds its model; bad configs are clear ValueErrors; the PPO interface."""
from pathlib import Path

import jax
import numpy as np
import pytest
from omegaconf import OmegaConf

from isli.models import ENCODER_NAMES, ArchConfig, ModelConfig, get_encoder, make_actor_critic, validate
from graphs import random_graph

ARCH_DIR = Path(__file__).resolve().parents[1] / "conf" / "arch"
SMALL = dict(d_model=16, n_layers=1, ssm_size=4, blocks=1, hidden=4, gat_heads=2, t2v_dim=2,
             head_hidden=8, head_layers=1)


def test_one_arch_file_per_encoder():
    assert sorted(p.stem for p in ARCH_DIR.glob("*.yaml")) == sorted(ENCODER_NAMES)


@pytest.mark.parametrize("path", sorted(ARCH_DIR.glob("*.yaml")), ids=lambda p: p.stem)
def test_arch_yaml_loads_and_builds(path):
    raw = OmegaConf.load(path)
    assert list(raw.defaults) == ["/schema_arch@_here_", "_self_"]  # Hydra composes these; the schema is ArchConfig
    body = OmegaConf.masked_copy(raw, [k for k in raw if k != "defaults"])
    assert "d_model" not in body and "model" not in body  # widths belong to the model node, not to arch
    arch = OmegaConf.merge(OmegaConf.structured(ArchConfig), body)
    assert arch.name == path.stem
    net = make_actor_critic(arch, OmegaConf.structured(ModelConfig(**SMALL)))
    obs = random_graph(0, (2, 1), 3)
    (_, (logits, value)), params = jax.eval_shape(  # traces the whole model, compiles nothing
        net.init_with_output, jax.random.PRNGKey(0), net.initialize_carry(1), obs, np.ones((2, 1), bool))
    assert logits.shape == (2, 1, 2, 13) and value.shape == (2, 1)
    assert set(params["params"]) == {"encoder", "s5", "actor", "critic"}


def test_typo_in_an_arch_file_fails_at_merge():
    with pytest.raises(Exception, match="nmae"):
        OmegaConf.merge(OmegaConf.structured(ArchConfig), OmegaConf.create({"nmae": "tgr"}))


def test_configs_as_dataclass_dict_and_dictconfig_agree():
    a = make_actor_critic(ArchConfig("ds"), ModelConfig(**SMALL))
    b = make_actor_critic({"name": "ds"}, SMALL)
    c = make_actor_critic(OmegaConf.create({"name": "ds"}), OmegaConf.create(SMALL))
    assert a == b == c
    assert make_actor_critic({}, {}).encoder == "tgr"  # defaults: the paper's model at the paper's size


@pytest.mark.parametrize(
    "arch, model, match",
    [
        ({"name": "tgrr"}, {}, r"'tgrr'.*ds, gat_ds, gat_ds_rn, tgr"),
        ({"nam": "tgr"}, {}, r"unknown key.*nam"),
        ({}, {"d_model": 0}, r"d_model must be >= 1, got 0"),
        ({}, {"d_model": -3}, r"d_model"),
        ({}, {"d_model": 12.5}, r"d_model must be an int"),
        ({}, {"n_layers": True}, r"n_layers must be an int"),
        ({}, {"ssm_size": 7}, r"ssm_size must be even.*7"),
        ({}, {"ssm_size": 12, "blocks": 4}, r"ssm_size=12.*blocks=4"),
        ({}, {"ssm_size": 16, "blocks": 3}, r"ssm_size=16.*blocks=3"),
        ({}, {"hidden": 10, "gat_heads": 4}, r"hidden=10.*gat_heads=4"),
        ({}, {"gat_heads": 0}, r"gat_heads must be >= 1"),
        ({}, {"t2v_dim": 1}, r"t2v_dim must be >= 2"),
        ({}, {"dt_min": 0.5, "dt_max": 0.1}, r"dt_min=0.5.*dt_max=0.1"),
        ({}, {"d_modle": 64}, r"unknown key.*d_modle"),
    ],
)
def test_bad_configs_raise_clear_value_errors(arch, model, match):
    with pytest.raises(ValueError, match=match):
        validate(arch, model)
    with pytest.raises(ValueError, match=match):
        make_actor_critic(arch, model)


def test_unknown_encoder_in_the_registry():
    with pytest.raises(ValueError, match=r"'gcn'.*allowed: ds, gat_ds, gat_ds_rn, tgr"):
        get_encoder("gcn")
