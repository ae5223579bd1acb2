"""Parameter counts per architecture, as a markdown table (for isli/models/PARAMS.md and the README).

    .venv/bin/python bench/param_counts.py [--preset paper]

Sizes come from conf/preset/<preset>.yaml's `model` node merged onto ModelConfig, so the table follows
the presets. Counting uses jax.eval_shape: nothing is initialised or compiled. Counts do not depend on N.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jax
import numpy as np
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from isli.models import ENCODER_NAMES, ModelConfig, make_actor_critic  # noqa: E402
from tests.graphs import random_graph  # noqa: E402

PARTS = ("encoder", "s5", "actor", "critic")


def preset_model(preset: str) -> ModelConfig:
    """ModelConfig with the `model` node of conf/preset/<preset>.yaml applied."""
    node = OmegaConf.load(ROOT / "conf" / "preset" / f"{preset}.yaml").get("model", {})
    return ModelConfig(**OmegaConf.to_container(OmegaConf.merge(OmegaConf.structured(ModelConfig), node)))


def count(name: str, model: ModelConfig) -> dict[str, int]:
    """Parameters per top-level part of the ActorCritic for encoder `name`."""
    net = make_actor_critic({"name": name}, model)
    obs = random_graph(0, (1, 1), 15)
    shapes = jax.eval_shape(net.init, jax.random.PRNGKey(0), net.initialize_carry(1), obs, np.ones((1, 1), bool))
    sizes = {p: sum(int(np.prod(x.shape)) for x in jax.tree.leaves(shapes["params"][p])) for p in PARTS}
    sizes["total"] = sum(sizes.values())
    return sizes


def table(preset: str) -> str:
    model = preset_model(preset)
    head = (f"Preset `{preset}`: S5 d_model={model.d_model} x {model.n_layers} layers, P={model.ssm_size} "
            f"(J={model.blocks}), hidden={model.hidden}, heads={model.gat_heads}, t2v_dim={model.t2v_dim}, "
            f"actor/critic {model.head_layers} x {model.head_hidden}.\n\n")
    rows = ["| arch | encoder | S5 stack | actor | critic | total |", "|---|---:|---:|---:|---:|---:|"]
    for name in ENCODER_NAMES:
        c = count(name, model)
        rows.append(f"| {name} | " + " | ".join(f"{c[p]:,}" for p in PARTS + ("total",)) + " |")
    return head + "\n".join(rows) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", action="append", help="conf/preset name(s); default: paper and cpu")
    args = ap.parse_args()
    print("\n".join(table(p) for p in (args.preset or ["paper", "cpu"])))


if __name__ == "__main__":
    main()
