"""Every config file composes; bad configs fail at composition with a message naming the bad value."""
from __future__ import annotations

import itertools

import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf import OmegaConf

from conftest import CONF, ROOT, compose_eval, compose_train, run_cli

GROUPS = ["env", "arch", "ppo", "preset", "logger"]


def group_files():
    for group in GROUPS:
        for path in sorted((CONF / group).glob("*.yaml")):
            yield group, path.stem


def is_eval_experiment(path) -> bool:
    return any(line.startswith("eval:") for line in path.read_text().splitlines())


@pytest.mark.parametrize("group,name", list(group_files()))
def test_every_group_file_composes(group, name):
    overrides = [f"+arch={name}"] if group == "arch" else ["+arch=tgr", f"{group}={name}"]
    cfg = compose_train(overrides)
    if group == "arch":
        assert cfg.arch.name == name
    elif group == "preset":
        assert cfg.preset_name == name
    else:  # every value the file sets is in the composed group (none is shadowed by the preset)
        own = OmegaConf.to_container(OmegaConf.load(CONF / group / f"{name}.yaml"))
        own.pop("defaults", None)
        assert {k: OmegaConf.select(cfg, f"{group}.{k}") for k in own} == own


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF / "hydra" / "launcher").glob("*.yaml")))
def test_every_launcher_composes(name):
    cfg = compose_train(["+arch=tgr", f"hydra/launcher={name}"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_.startswith("hydra_plugins.")


@pytest.mark.parametrize("path", sorted((ROOT / "experiments").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_experiment_composes(path):
    if is_eval_experiment(path):
        cfg = compose_eval([f"+experiment={path.stem}", "run=some_run"])
        assert cfg.eval.name == path.stem
    else:
        cfg = compose_train([f"+experiment={path.stem}"])
        assert cfg.arch is not None


@pytest.mark.parametrize("path", sorted((ROOT / "sweeps").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_sweep_composes(path):
    cfg = compose_train([f"+sweep={path.stem}"], return_hydra_config=True)
    # arch_comparison's tgr jobs are make train's committed runs, trained without the label (it is part of a run's
    # identity), so that sweep alone carries none
    assert cfg.sweep_name == (None if path.stem == "arch_comparison" else path.stem)
    assert len(cfg.hydra.sweeper.params) >= 1


def expand_sweep(name: str, extra=()) -> list[list[str]]:
    """The job list Hydra's basic sweeper would launch for +sweep=name."""
    cfg = compose_train([f"+sweep={name}"], return_hydra_config=True)
    sweep_overrides = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()] + list(extra)
    parsed = OverridesParser.create().parse_overrides(sweep_overrides)
    batches = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    return [job for batch in batches for job in batch]


def test_grid_search_expands_to_table_one():
    jobs = expand_sweep("grid_search")
    assert len(jobs) == 16
    combos = {tuple(sorted(job)) for job in jobs}
    expected = {
        tuple(sorted([f"ppo.clip_eps={c}", f"ppo.ent_coef={e}", f"model.d_model={d}", f"model.n_layers={n}"]))
        for c, e, d, n in itertools.product(["0.2", "0.3"], ["0.01", "0.02"], ["128", "256"], ["2", "4"])
    }
    assert combos == expected
    for job in jobs:  # every job composes into the schema
        cfg = compose_train(["+sweep=grid_search", *job])
        assert cfg.arch.name == "tgr"


def test_arch_comparison_expands_to_four_archs_by_three_seeds_of_make_trains_recipe():
    """12 jobs, one run each; every job is `make train`'s recipe but for its arch, and the tgr jobs are the committed
    seeds of trained/long_budget (the same run ids), so the sweep skips them and resumes across sittings."""
    from isli.config import to_container
    from isli.runs.record import SHIPPED_ROOT, recipe_hash, run_id_for

    jobs = expand_sweep("arch_comparison")
    assert sorted(map(tuple, jobs)) == sorted((f"arch={a}", f"seed={s}")
                                              for a in ("ds", "gat_ds", "gat_ds_rn", "tgr") for s in range(3))
    make_train = to_container(compose_train(["+arch=tgr"]))
    for job in jobs:
        cfg = compose_train(["+sweep=arch_comparison", *job])
        arch = job[0].split("=")[1]
        assert cfg.num_seeds == 1 and cfg.arch.name == arch and cfg.output_root == "trained/long_budget"
        if arch == "tgr":
            run_id = run_id_for(to_container(cfg))
            assert (SHIPPED_ROOT / "long_budget" / "runs" / run_id / "checkpoints").is_dir(), run_id
            assert recipe_hash(to_container(cfg)) == recipe_hash(make_train)


def test_wandb_is_offline_by_default():
    cfg = compose_train(["+arch=tgr"])
    assert cfg.logger.name == "wandb" and cfg.logger.mode == "offline"


def test_preset_cpu_is_default_and_arch_is_not():
    cfg = compose_train([])
    assert cfg.preset_name == "cpu"
    assert cfg.arch is None


def test_preset_cpu_n6_composes_set_a_from_its_one_overlay():
    """The former N = 6 default trains in set A, whose values live in conf/env/isli_set_a.yaml alone; a command that
    names an env gets that env's contact model."""
    from isli.evaluate.schema import env_overlay

    n6 = compose_train(["+arch=tgr", "preset=cpu_n6"])
    assert env_overlay("isli_set_a") == {"r_p": 0.3, "push_cap": None}
    assert (n6.env.r_p, n6.env.push_cap, n6.env.num_agents) == (0.3, None, 6)
    named = compose_train(["+arch=tgr", "preset=cpu_n6", "env=isli"])
    assert (named.env.r_p, named.env.push_cap, named.env.num_agents) == (0.15, 0.5, 6)


def test_wrong_type_fails_at_composition():
    with pytest.raises(ConfigCompositionException) as err:
        compose_train(["+arch=tgr", "ppo.clip_eps=abc"])
    assert "clip_eps" in str(err.value.__cause__ or err.value)


def test_unknown_key_fails_at_composition():
    with pytest.raises(ConfigCompositionException) as err:
        compose_train(["+arch=tgr", "ppo.clip_epz=0.1"])
    assert "clip_epz" in str(err.value)


def test_unknown_arch_lists_the_choices():
    with pytest.raises(MissingConfigException) as err:
        compose_train(["+arch=unknown"])
    message = str(err.value)
    assert "unknown" in message
    for name in ("ds", "gat_ds", "gat_ds_rn", "tgr"):
        assert name in message


def test_cli_without_arch_exits_with_the_choices(tmp_path):
    result = run_cli("isli.train", "logger=none", cwd=tmp_path, timeout=120)
    assert result.returncode == 2
    assert "+arch=NAME" in result.stderr
    for name in ("ds", "gat_ds", "gat_ds_rn", "tgr"):
        assert name in result.stderr
    assert not (tmp_path / "outputs" / "runs").exists()


@pytest.mark.parametrize(
    "override,needle",
    [("env.num_agents=1", "num_agents"), ("env.r_p=-0.3", "r_p"), ("ppo.num_minibatches=3", "num_minibatches")],
)
def test_cli_bad_values_exit_with_a_clear_message(tmp_path, override, needle):
    result = run_cli("isli.train", "+arch=tgr", "preset=smoke", "logger=none", override, cwd=tmp_path, timeout=180)
    assert result.returncode == 2, result.stderr[-2000:]
    assert needle in result.stderr and "Traceback" not in result.stderr


def test_cli_wrong_type_names_the_key(tmp_path):
    result = run_cli("isli.train", "+arch=tgr", "ppo.clip_eps=abc", cwd=tmp_path, timeout=120)
    assert result.returncode == 2  # Hydra's composition error: a usage error under the project's convention
    assert "clip_eps" in result.stderr and "abc" in result.stderr


def test_sweep_over_missing_key_is_refused(tmp_path):
    result = run_cli("isli.train", "-m", "+arch=tgr", "ppo.no_such_key=1,2", "logger=none", cwd=tmp_path, timeout=120)
    assert result.returncode == 2
    assert "no_such_key" in result.stderr


def test_a_run_carries_one_typed_config_whose_dict_is_the_composed_one():
    """From the command line to the compiled programs a run's config is the schema's IsliConfig (isli.config.typed);
    its plain dict, which the record stores and the run id hashes, is the composed one, so either form names the
    same run. make_setup takes that form only."""
    from isli.config import CurriculumConfig, IsliConfig, PPOConfig, to_container, typed
    from isli.env.config import EnvConfig
    from isli.models.config import ArchConfig, ModelConfig
    from isli.train.setup import make_setup

    composed = compose_train(["+arch=tgr"])
    config = typed(to_container(composed))
    assert isinstance(config, IsliConfig)
    assert [type(part) for part in (config.ppo, config.env, config.model, config.arch, config.curriculum)] == [
        PPOConfig, EnvConfig, ModelConfig, ArchConfig, CurriculumConfig]
    assert to_container(config) == to_container(composed)
    with pytest.raises(TypeError, match=r"make_setup takes the typed config \(isli.config.typed\(container\)\), "
                                        r"not DictConfig"):
        make_setup(composed)


def test_the_speed_mix_sweep_is_make_trains_recipe_with_the_mixture_alone():
    from omegaconf import OmegaConf

    assert expand_sweep("speed_mix") == [["seed=0"], ["seed=1"], ["seed=2"]]
    mixed = OmegaConf.to_container(compose_train(["+sweep=speed_mix", "seed=1"]), resolve=True)
    plain = OmegaConf.to_container(compose_train(["+arch=tgr", "seed=1"]), resolve=True)
    assert mixed["curriculum"].pop("v_max_mix") == [0.23, 0.5] and plain["curriculum"].pop("v_max_mix") is None
    watched = ("sweep_name", "output_root", "train", "logger")  # where it lands and how it is watched
    assert {k: v for k, v in mixed.items() if k not in watched} == {k: v for k, v in plain.items() if k not in watched}
