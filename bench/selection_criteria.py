"""How well each checkpoint-selection criterion sees the zero-shot skill: its score on every kept checkpoint
against the held-out N = 19 probe's, for one run.

Reads `RUN/selected/<criterion>.json` (isli/train/select.py), which lists every candidate's argmax q, for every
criterion the run was selected by; the held-out selection's candidates are the N = 19 probe logged while training.
Prints one row per candidate (update, seed, each criterion's argmax q), then per criterion: the Spearman rank
correlation of its score with the N = 19 probe's over all candidates (seeds pooled, and per seed) and over the
candidates of the second half of training (seeds pooled), its choice per
seed and what the N = 19 probe read there. No JAX: run the selections first.

    .venv/bin/python -m isli.train.select RUN --criterion heldout   # and validation, midway
    .venv/bin/python bench/selection_criteria.py --run RUN
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd
from scipy.stats import spearmanr

from isli.report.frames import markdown_table

REFERENCE = "heldout"  # the probe at the test's swarm size: what the other criteria try to see without using it


def candidate_scores(selected: Path) -> tuple[pd.DataFrame, dict]:
    """Wide table (update, seed) -> argmax q per criterion, and each criterion's record."""
    records = {p.stem: json.loads(p.read_text()) for p in sorted(selected.glob("*.json"))}
    if REFERENCE not in records:
        raise SystemExit(f"error: {selected} holds no {REFERENCE}.json: run python -m isli.train.select RUN "
                         f"--criterion {REFERENCE} first (found: {', '.join(records) or 'none'})")
    frames = [pd.DataFrame(r["candidates"]).set_index(["update", "seed"])["argmax_q"].rename(name)
              for name, r in records.items()]
    return pd.concat(frames, axis=1, join="inner").reset_index(), records


def criterion_summary(table: pd.DataFrame, records: dict) -> pd.DataFrame:
    """Per criterion: its N, rank correlation with the reference (pooled and per seed), and its choices."""
    reference = table.set_index(["update", "seed"])[REFERENCE]
    rows = []
    for name, record in records.items():
        rho = spearmanr(table[name], table[REFERENCE]).statistic
        per_seed = [spearmanr(g[name], g[REFERENCE]).statistic for _, g in table.groupby("seed")]
        late = table[table["update"] >= table["update"].max() / 2]  # where a choice is made: early ones all fail
        rho_late = spearmanr(late[name], late[REFERENCE]).statistic
        chosen = [(c["seed"], c["update"]) for c in record["chosen"]]
        rows.append({"criterion": name, "N": record["num_agents"], "episodes": record["episodes"],
                     "spearman vs N=19 probe": round(float(rho), 2),
                     "per seed": " / ".join(f"{r:.2f}" for r in per_seed),
                     "second half of training": round(float(rho_late), 2),
                     "chosen updates": " / ".join(str(u) for _, u in chosen),
                     "N=19 probe there": " / ".join(f"{reference.get((u, s), float('nan')):.1%}" for s, u in chosen)})
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", required=True, help="a trained run's folder with selected/*.json")
    args = parser.parse_args()
    selected = Path(args.run) / "selected"
    table, records = candidate_scores(selected)
    print(f"run {Path(args.run).name}: {len(table)} candidates (update x seed), argmax q per criterion")
    shown = table.copy()
    for name in records:
        shown[name] = shown[name].map(lambda x: f"{x:.1%}")
    print(markdown_table(shown))
    print()
    print(markdown_table(criterion_summary(table, records)))


if __name__ == "__main__":
    main()
