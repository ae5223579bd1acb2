"""The behaviour pin: numbers a smoke training and a smoke evaluation produced before the package move
(issue 14), kept in tests/golden/*.json, and the check that today's code still produces them.

On the CPU model that recorded a file the comparison is exact (bit for bit). On another CPU model XLA may
vectorise reductions differently, so the same program differs in the last bits and a few PPO updates
amplify that; there the check allows a relative 1e-3. Set ISLI_RECORD_PIN=1 to (re)write a file, which is
only right when a change is meant to alter behaviour, and the commit must say why.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "golden"
CROSS_CPU_RTOL = 1e-3


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo ('unknown' elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def _plain(values: dict) -> dict:
    return {k: np.asarray(v, dtype=float).ravel().tolist() for k, v in sorted(values.items())}


def check_pinned(name: str, values: dict) -> None:
    """Compare `values` (name -> array-like of numbers) with tests/golden/<name>.json, or record it."""
    path = GOLDEN / f"{name}.json"
    got = _plain(values)
    if os.environ.get("ISLI_RECORD_PIN") == "1":
        path.write_text(json.dumps({"cpu": cpu_model(), "values": got}, indent=1) + "\n")
        return
    pinned = json.loads(path.read_text())
    assert sorted(got) == sorted(pinned["values"]), f"{name}: the pinned quantities changed"
    exact = pinned["cpu"] == cpu_model()
    for key, want in pinned["values"].items():
        have = got[key]
        assert len(have) == len(want), f"{name}.{key}: {len(have)} values, pinned {len(want)}"
        for i, (h, w) in enumerate(zip(have, want)):
            same = (math.isnan(h) and math.isnan(w)) or (h == w if exact else
                                                         math.isclose(h, w, rel_tol=CROSS_CPU_RTOL, abs_tol=1e-6))
            assert same, f"{name}.{key}[{i}] = {h!r}, pinned {w!r} ({'exact' if exact else 'cross-CPU'} check)"


def evaluation_fingerprint(surface, episodes, summary) -> dict:
    """The numbers an evaluation reports: the surface, every episode's outcome, accuracy, ECE and Brier."""
    keys = ["num_agents", "v_max", "seed"]
    surface = surface.sort_values(keys)
    episodes = episodes.sort_values([*keys, "env_setting", "prober", "episode"])
    out = {f"surface.{c}": surface[c] for c in ("num_agents", "v_max", "seed", "episodes", "mean_return",
                                                "accuracy", "mean_confidence", "mean_time_to_id_s")}
    out.update({f"episodes.{c}": episodes[c] for c in ("leader", "prediction", "confidence", "correct",
                                                       "episode_return", "time_to_id_s", "prediction_recursive",
                                                       "confidence_recursive")})
    out.update({f"summary.{k}": summary[k] for k in ("accuracy", "accuracy_ci", "ece", "brier", "accuracy_recursive",
                                                     "ece_recursive")})
    return out
