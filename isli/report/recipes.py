"""Which train runs are seeds of one recipe, and what tells the recipes apart: the curves of the training figures
average seeds of one recipe only and are labelled by the settings in which their recipes differ.

A recipe is a run's resolved config without what does not change what is learned: the seeds, where the record
lives, the logger and the `train` node (chunking, checkpoints, the held-out probe: a run with the probe learns
exactly what it learns without, tests/test_train_heldout.py). A key that an older record lacks takes the schema's
default, as it does when that run is evaluated (isli.config.typed).
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from isli.config import to_container, typed
from isli.runs.record import RunRecord

NOT_RECIPE = ("seed", "num_seeds", "sweep_name", "preset_name", "recipe_name", "output_root", "resume", "progress",
              "wait", "logger", "notes", "train")
"""Root keys of a run's config that do not change what it learns."""

INERT_WITHOUT = {"ppo.imitation_teacher": "ppo.imitation_coef"}
"""A setting that has no effect while the other one is 0 (no imitation: no teacher), so it is left out then."""

LABEL_ORDER = ("arch.name", "env.leader_rule", "env.goal_tol", "ppo.imitation_teacher", "ppo.imitation_coef",
               "ppo.leader_coef", "ppo.reward_scale", "env.v_max", "env.num_agents")
"""The settings preferred in a label, first to last, among those that tell recipes apart (the rest by name)."""

SHORT_NAMES = {"ppo.imitation_teacher": "teacher", "ppo.total_timesteps": "env steps"}
"""Names a label uses for settings whose own name is long (others: the last part of the key)."""

ARCH_LABELS = {"ds": "DS", "gat_ds": "GAT+DS", "gat_ds_rn": "GAT+(DS+RN)", "tgr": "TGR (ours)"}
"""The encoders as the paper names them."""


def _flat(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = tuple(value) if isinstance(value, list) else value
    return out


def recipe_of(config: dict) -> dict:
    """{dotted key: value} of a run's config.yaml contents: the settings that shape what it learns.

    E.g. {"seed": 3, "ppo": {"lr": 1e-3, "imitation_coef": 0.0, "imitation_teacher": "oracle_station"}, ...}
    -> {"ppo.lr": 0.001, "ppo.imitation_coef": 0.0, ...} without "seed" and without the inert teacher.
    """
    flat = _flat(to_container(typed({k: v for k, v in config.items() if k not in NOT_RECIPE})))
    flat = {k: v for k, v in flat.items() if k.split(".")[0] not in NOT_RECIPE}
    for key, switch in INERT_WITHOUT.items():
        if not flat.get(switch):
            flat.pop(key, None)
    return flat


def _value_text(value) -> str:
    if isinstance(value, str):
        return value.removeprefix("oracle_")  # the teachers are oracles (isli.probers): "station", "intercept"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 100_000:
        return f"{value / 1e6:g}M"
    return "–" if value is None else str(value)


def _rank(key: str) -> tuple:
    return (LABEL_ORDER.index(key) if key in LABEL_ORDER else len(LABEL_ORDER), key)


def distinguishing_keys(recipes: list[dict]) -> list[str]:
    """Few keys whose values tell every pair of recipes apart, in LABEL_ORDER and then by name.

    The keys of LABEL_ORDER are taken first, each if it separates a pair still alike; then, greedily, the key that
    separates the most pairs still alike, until none is. E.g. with LABEL_ORDER empty, recipes {a: 1, b: 1, c: 0},
    {a: 2, b: 1, c: 1}, {a: 2, b: 2, c: 1} -> ["a", "b"]: c separates no pair that a and b leave alike.
    """
    keys = sorted(set().union(*recipes) if recipes else set(), key=_rank)
    alike = [(i, j) for i in range(len(recipes)) for j in range(i + 1, len(recipes))]

    def separated(key):
        return [(i, j) for i, j in alike if repr(recipes[i].get(key)) != repr(recipes[j].get(key))]

    chosen = []
    for key in [k for k in keys if k in LABEL_ORDER]:
        split = separated(key)
        if split:
            chosen.append(key)
            alike = [pair for pair in alike if pair not in split]
    while alike:
        best = max(keys, key=lambda k: len(separated(k)))
        split = separated(best)
        if not split:  # identical recipes: nothing tells them apart
            break
        chosen.append(best)
        alike = [pair for pair in alike if pair not in split]
    return sorted(chosen, key=_rank)


def recipe_label(recipe: dict, keys: list[str]) -> str:
    """'leader_rule=paper, goal_tol=0, …' over `keys` (SHORT_NAMES or the last part of each key; the encoder by its
    paper name; '–' for a setting that does not apply)."""
    items = [ARCH_LABELS.get(recipe.get(k), str(recipe.get(k))) if k == "arch.name"
             else f"{SHORT_NAMES.get(k, k.rsplit('.', 1)[-1])}={_value_text(recipe.get(k))}" for k in keys]
    return ", ".join(items) if items else "one recipe"


def read_config(run_path) -> dict:
    """A run record's config.yaml as a dict ({} where it has none)."""
    record = RunRecord(Path(str(run_path)))
    return (record.read_config() or {}) if record.config_path.exists() else {}


def label_runs_by_recipe(runs: pd.DataFrame) -> dict[str, str]:
    """{run_id: its recipe's label}: runs of one recipe share a label, and no two recipes do.

    runs: index rows with run_id, path and arch. Each label names the settings that tell the recipes present apart
    (distinguishing_keys), so a figure of the encoder sweep reads 'GAT+DS' and so on, and a figure of every run
    names what each recipe changed.
    """
    recipes = {}
    for _, r in runs.iterrows():
        recipe = recipe_of(read_config(r["path"]))
        if isinstance(r.get("arch"), str):  # the index knows a run's encoder even where its config.yaml is partial
            recipe["arch.name"] = r["arch"]
        recipes[str(r["run_id"])] = recipe
    distinct = list({repr(sorted(rec.items())): rec for rec in recipes.values()}.values())
    keys = distinguishing_keys(distinct)
    return {run_id: recipe_label(rec, keys) for run_id, rec in recipes.items()}


def encoder_comparison(runs: pd.DataFrame) -> pd.DataFrame:
    """The rows of `runs` that compare encoders: the runs of the one recipe (but for arch.name) trained with the most
    encoders, at least two; of two such recipes, the one with more runs. Empty where no recipe has two encoders.

    This finds `make sweep-arch`'s runs by what they are rather than by a label: they carry none, since a label is
    part of a run's identity and the comparison's tgr seeds are `make train`'s runs."""
    groups: dict[str, list] = {}
    for i, r in runs.iterrows():
        recipe = recipe_of(read_config(r["path"]))
        arch = r.get("arch") if isinstance(r.get("arch"), str) else recipe.get("arch.name")
        recipe.pop("arch.name", None)
        groups.setdefault(repr(sorted(recipe.items())), []).append((i, arch))
    best = max(groups.values(), key=lambda g: (len({a for _, a in g}), len(g)), default=[])
    if len({a for _, a in best}) < 2:
        return runs.iloc[:0]
    return runs.loc[[i for i, _ in best]]
