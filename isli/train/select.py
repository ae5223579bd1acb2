"""Checkpoint selection: for each trained seed, the kept checkpoint whose prober finds the leader most often.

Why: one recipe's held-out accuracy swings between probes and a seed can lose its skill late, so the last
checkpoint is a draw (the measurements: docs/configs.md, "Checkpoint selection"). Training keeps every
`train.keep_every_updates`-th checkpoint (isli.runs.checkpoint); this picks one per seed and stitches them into
`<run>/selected/<criterion>/` beside `<run>/selected/<criterion>.json`, which lists every candidate's score.
`python -m isli.evaluate run=<run> eval.checkpoint=<criterion>` evaluates it.

Criteria (CRITERIA), each a function (setup, cfg, record, steps, episodes) -> {"argmax_q": (steps, seeds), ...}:
- `validation`: greedy episodes at the run's own training point (its N, v_max and env), on a key stream of their
  own. Nothing of the test size is seen, so the test stays zero-shot; it saturates late in training, so it cannot
  see a zero-shot collapse.
- `midway`: the same greedy episodes at the swarm size halfway between the training N and the held-out probe's
  (the test's) N, rounded down: 17 for the default run (trained at 15, tested at 19). It sees neither size, so the
  test stays zero-shot, but it asks the question the test asks, whether the skill carries to a larger swarm.
  `recipe=identify` runs it once training completes (train.select_after).
- `heldout`: the held-out probe logged while training (train.heldout_*, N = 19 by default): free, and it sees
  the zero-shot skill, but it chooses on the test's swarm size (other episodes than the evaluation's); a report
  must say so.

The score is argmax q (the estimator-free identification) over the episodes of isli.train.heldout; ties go to the
later checkpoint. The selection reads the run and writes only under selected/: the run's checkpoints and metrics
are never touched.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from isli.runs.record import RunRecord
from isli.runs.cli import OneLineParser, exit_with, outcome

VALIDATION_KEY = 0x7A11D  # the validation episodes' key stream (the held-out probe's is heldout.HELDOUT_KEY)


class CheckpointSelectionError(ValueError):
    """A run the selection cannot use; the message names the run and what is needed."""


def choose(scores: np.ndarray, steps: list[int]) -> list[int]:
    """Per seed, the step of the highest score; ties go to the later step. scores: (len(steps), seeds)."""
    scores = np.asarray(scores, float)
    if scores.ndim != 2 or scores.shape[0] != len(steps) or not len(steps):
        raise ValueError(f"scores of shape {scores.shape} do not match {len(steps)} steps")
    if np.isnan(scores).any():
        raise ValueError("a candidate's score is NaN: every kept checkpoint needs a score")
    flipped = scores[::-1]  # argmax returns the first maximum; reversed, that is the latest step
    return [steps[len(steps) - 1 - int(i)] for i in np.argmax(flipped, axis=0)]


def _greedy_scores(setup, cfg, record, steps, episodes, num_agents: int) -> dict:
    """Greedy validation episodes at N = num_agents and the run's v_max and env, for every kept step."""
    import jax

    from isli.runs.checkpoint import restore_params
    from isli.train.heldout import make_heldout

    probe = make_heldout(setup, cfg.seed, num_agents, float(cfg.env.v_max), episodes, stream=VALIDATION_KEY)
    rows = [jax.device_get(probe(restore_params(record.checkpoint_dir, step))) for step in steps]
    return {"argmax_q": np.stack([np.asarray(r["heldout_argmax_q"]) for r in rows]),
            "leader_share": np.stack([np.asarray(r["heldout_leader_share"]) for r in rows]),
            "num_agents": int(num_agents), "v_max": float(cfg.env.v_max), "episodes": int(episodes)}


def _validation_scores(setup, cfg, record, steps, episodes) -> dict:
    """Greedy episodes at the run's training point."""
    return _greedy_scores(setup, cfg, record, steps, episodes, int(cfg.env.num_agents))


def midway_num_agents(train_n: int, test_n: int) -> int:
    """The swarm size halfway between training and test, rounded down; one that is neither, or an error."""
    n = (int(train_n) + int(test_n)) // 2
    if n in (train_n, test_n):
        raise CheckpointSelectionError(f"no swarm size lies between the training N = {train_n} and the held-out "
                                       f"probe's N = {test_n} (train.heldout_num_agents): use --criterion validation")
    return n


def _midway_scores(setup, cfg, record, steps, episodes) -> dict:
    """Greedy episodes halfway between the training N and the test's N (neither is seen)."""
    n = midway_num_agents(int(cfg.env.num_agents), int(cfg.train.heldout_num_agents))
    return _greedy_scores(setup, cfg, record, steps, episodes, n)


def _heldout_scores(setup, cfg, record, steps, episodes) -> dict:
    """The held-out probe's logged numbers on the update each step's checkpoint ends (step - 1)."""
    metrics = record.read_metrics()
    if metrics is None or "heldout_argmax_q" not in metrics:
        raise CheckpointSelectionError(f"run {record.path.name} logged no held-out probe (train.heldout_every_updates=0): "
                             "use --criterion validation")
    probes = metrics.dropna(subset=["heldout_argmax_q"])
    table = {name: probes.pivot_table(index="update", columns="seed", values=f"heldout_{name}")
             for name in ("argmax_q", "leader_share")}
    missing = [s for s in steps if s - 1 not in table["argmax_q"].index]
    if missing:
        raise CheckpointSelectionError(f"run {record.path.name}: no held-out probe on the updates of checkpoints {missing}; "
                             "use --criterion validation")
    out = {name: t.loc[[s - 1 for s in steps]].to_numpy() for name, t in table.items()}
    return out | {"num_agents": int(cfg.train.heldout_num_agents), "v_max": float(cfg.train.heldout_v_max),
                  "episodes": int(cfg.train.heldout_episodes)}


CRITERIA = {"validation": _validation_scores, "midway": _midway_scores, "heldout": _heldout_scores}


def _stitch(record: RunRecord, chosen: list[int]):
    """One parameter tree whose seed s is seed s of checkpoint chosen[s]."""
    import jax

    from isli.runs.checkpoint import restore_params

    trees = {step: restore_params(record.checkpoint_dir, step) for step in sorted(set(chosen))}
    per_seed = [jax.tree_util.tree_map(lambda x: np.asarray(x)[s], trees[step]) for s, step in enumerate(chosen)]
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *per_seed)


def check_criterion(criterion: str) -> None:
    """One clear error for a name that is not in CRITERIA."""
    if criterion not in CRITERIA:
        raise CheckpointSelectionError(f"criterion {criterion!r} is unknown; allowed: {', '.join(CRITERIA)}")


def validate_select_after(train, num_agents: int) -> None:
    """One clear error for train.select_after / select_episodes that the selection could not carry out."""
    for criterion in train.select_after:
        check_criterion(criterion)
    if train.select_after and train.keep_every_updates <= 0:
        raise CheckpointSelectionError(f"train.select_after={list(train.select_after)!r} needs kept checkpoints to "
                                       "choose among: set train.keep_every_updates > 0")
    if train.select_episodes < 1:
        raise CheckpointSelectionError(f"train.select_episodes={train.select_episodes!r} must be >= 1")
    if "midway" in train.select_after:
        midway_num_agents(num_agents, train.heldout_num_agents)


def select_after(cfg, run: Path) -> None:
    """Each criterion of train.select_after on a completed run (already-made selections are kept as they are)."""
    for criterion in cfg.train.select_after:
        try:
            select(run, criterion, cfg.train.select_episodes)
        except CheckpointSelectionError as err:  # the run is complete and kept; say why there is no selection
            print(f"[isli] no {criterion} selection for run {Path(run).name}: {err}", flush=True)


def select(run: str | Path, criterion: str, episodes: int = 200, log=print) -> dict:
    """Score every kept checkpoint of a completed run by `criterion`, write the chosen parameters; return the
    selection record (also in <run>/selected/<criterion>.json)."""
    check_criterion(criterion)
    if episodes < 1:
        raise CheckpointSelectionError(f"episodes={episodes!r} must be >= 1")
    record = RunRecord(Path(run))
    if not record.config_path.exists():
        raise CheckpointSelectionError(f"{run}: not a run folder (it needs config.yaml and checkpoints/)")
    status = record.read_summary().get("status")
    if status != "completed":
        raise CheckpointSelectionError(f"run {record.path.name} is {status or 'not started'}: select once training completed")
    out_json = record.selected_dir / f"{criterion}.json"
    if out_json.exists():
        log(f"[select] {record.path.name}: already selected by {criterion} ({out_json})")
        return json.loads(out_json.read_text())
    steps = record.saved_steps()
    if len(steps) < 2:
        raise CheckpointSelectionError(f"run {record.path.name} kept {len(steps)} checkpoint(s): nothing to choose among; "
                             "train with train.keep_every_updates > 0")
    from isli.config import typed
    from isli.runs.checkpoint import Checkpoints
    from isli.train.setup import make_setup

    cfg = typed(record.read_config())
    log(f"[select] {record.path.name}: scoring {len(steps)} checkpoints by {criterion}")
    scores = CRITERIA[criterion](make_setup(cfg), cfg, record, steps, episodes)
    chosen = choose(scores["argmax_q"], steps)
    target = record.selected_dir / criterion
    shutil.rmtree(target, ignore_errors=True)  # without its json, a folder there is an interrupted selection
    saver = Checkpoints(target, keep=1)
    try:
        saver.save(0, {"train_state": {"params": _stitch(record, chosen)}})
    finally:
        saver.close()
    seeds = range(len(chosen))
    result = {
        "run_id": record.path.name, "criterion": criterion, "score": "argmax q",
        "num_agents": scores["num_agents"], "v_max": scores["v_max"], "episodes": scores["episodes"],
        "chosen": [{"seed": s, "update": chosen[s], "argmax_q": float(scores["argmax_q"][steps.index(chosen[s]), s]),
                    "last_argmax_q": float(scores["argmax_q"][-1, s])} for s in seeds],
        "candidates": [{"update": step, "seed": s, "argmax_q": float(scores["argmax_q"][i, s]),
                        "leader_share": float(scores["leader_share"][i, s])}
                       for i, step in enumerate(steps) for s in seeds],
    }
    tmp = out_json.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, out_json)  # written last: a selection whose json exists is complete
    for c in result["chosen"]:
        log(f"[select]   seed {c['seed']}: update {c['update']} (argmax q {c['argmax_q']:.1%} at N = "
            f"{result['num_agents']}, v {result['v_max']}; the last checkpoint {c['last_argmax_q']:.1%})")
    return result


def main(argv: list[str]) -> int:
    parser = OneLineParser(prog="python -m isli.train.select", description=__doc__.split("\n")[0])
    parser.add_argument("run", help="the trained run's folder (outputs/runs/<id> or trained/runs/<id>)")
    # no default: the criteria answer different questions (the module docstring), the user names one
    parser.add_argument("--criterion", required=True, help=f"one of {', '.join(CRITERIA)}")
    parser.add_argument("--episodes", type=int, default=200, help="validation episodes per checkpoint")
    args = parser.parse_args(argv)
    # a bad argument is one line and exit 2; anything else (a damaged checkpoint) one line, its traceback in a file
    return int(outcome(lambda: select(args.run, args.criterion, args.episodes)))


if __name__ == "__main__":
    exit_with(main(sys.argv[1:]))
