"""Where a figure or a table came from, in one line: its preset, the machines that ran its runs (their summaries'
`machine`: device, CPU model, cores) and the run ids."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd


def machine_of(path) -> str | None:
    """The `machine` key of a run folder's summary.json, if there is one."""
    try:
        value = json.loads((Path(str(path)) / "summary.json").read_text()).get("machine")
    except (OSError, ValueError, AttributeError):
        return None
    return str(value) if value else None


def provenance(runs: pd.DataFrame) -> str:
    """The footer every figure carries: '<preset> preset · <machine> · runs ...' (or 'preset ?')."""
    presets = sorted({str(p) for p in runs.get("preset", pd.Series(dtype=object)).dropna()})
    parts = [f"{', '.join(presets)} preset" if presets else "preset ?"]
    machines = sorted({m for m in map(machine_of, runs.get("path", [])) if m})
    if machines:
        parts.append(", ".join(machines))
    ids = [str(r) for r in runs.get("run_id", [])]
    if ids:
        parts.append(("run " if len(ids) == 1 else f"{len(ids)} runs: ") + ", ".join(ids[:4])
                     + (" …" if len(ids) > 4 else ""))
    return " · ".join(parts)
