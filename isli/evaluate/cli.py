"""The evaluation app: `python -m isli.evaluate +experiment=NAME run=RUN [eval.key=value ...]`.

RUN is a trained run's folder or its run id (looked up in the run index under `output_root`).
The trained prober (every trained seed of the checkpoint) is rolled out zero-shot on a grid of
swarm sizes N and agent speeds v_max (isli.evaluate.rollout: one compile per N, speeds and episodes
vmapped), its interactions are turned into a leader posterior by the Bayesian KDE estimator
(isli.estimator, fitted on calibration episodes disjoint from the test episodes), and the results
land in one eval record:

    <output_root>/evals/<experiment>-<10 hex of hash(source run id + resolved eval config)>/
        config.yaml  summary.json  surface.parquet  episodes.parquet  accuracy.parquet
        reliability.parquet  posterior.parquet  meta.json  trajectory.npz  likelihood-*.npz

Rerunning the same evaluation finds the same folder and skips it when completed. A multirun
(`-m ... eval.num_agents=6,7,8`) makes one record per job; with `eval.merge_parts=true` every
finished part also refreshes a merged record of all completed parts with the same experiment,
source run and config (but N): `<experiment>-<hash>` with `merged_from` in its summary.

Definitions (paper, policy.tex "Final leader identification task"; sim_results.tex):
* prediction = argmax of the final posterior; confidence = the final posterior of the prediction.
* time to identification: the first time after which the true leader's posterior stays above
  eval.estimator.threshold (0.9) until the episode ends; inf when never (identified = False). The
  surface's mean_time_to_id_s averages the identified episodes only (NaN when none was).
* the motion classifier has no posterior over time: it decides once, after the whole episode, so
  identified = its probability for the true leader > threshold, and time_to_id_s = the episode's length.
* the passive ghost never interacts, so its likelihood is flat and its posterior uniform (chance).
* a step at which the prober sees no agent holds the last belief; the final row is the episode's last step.
* disconnection recovery: p_before = the leader's posterior just before the hiding; the
  recovery threshold is min(p_before, 0.9); recovery time = time from the hiding until the leader's
  posterior is back at or above the threshold after its lowest post-hiding value (0 if it never
  fell below it; inf if it never came back before the episode ended).
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

from isli.evaluate.config import EVALS_DIR, eval_identity, register_eval_configs, typed_eval
from isli.runs.cli import exit_with, hydra_exit, leave, mark_task_started, outcome
from isli.evaluate.source import load_source, resolve_run
from isli.runs.exit_codes import ExitCode
from isli.runs.lifecycle import run_lifecycle
from isli.runs.machine import machine_description
from isli.runs.record import RunRecord

def run_evaluation(cfg, overrides: str = "", log=print) -> dict:
    """Evaluate (or skip, if completed) the eval record this config identifies; return its summary."""
    ev = typed_eval(cfg.eval)
    output_root = Path(cfg.output_root)
    source_record = resolve_run(cfg.run, output_root)
    source_summary = source_record.read_summary()
    source_run = source_summary.get("run_id", source_record.path.name)
    eval_id = f"{ev.name}-{eval_identity(source_run, ev)}"
    record = RunRecord(output_root / EVALS_DIR / eval_id)
    with run_lifecycle(record, wait=bool(cfg.get("wait", False)), log=log) as life:
        previous = record.read_summary()
        if previous.get("status") == "completed":
            log(f"[eval] {eval_id} is already completed: nothing to do ({record.path})")
            return previous
        summary = _evaluate(cfg, ev, life, eval_id, source_record, source_summary, previous, overrides, log)
    if summary.get("merge_group") is not None:
        from isli.evaluate.merge import merge_parts

        merge_parts(output_root, summary, ev, log=log)
    print_headline(summary, log)
    return summary


def _evaluate(cfg, ev, life, eval_id: str, source_record: RunRecord, source_summary: dict,
              previous: dict, overrides: str, log) -> dict:
    """run_evaluation's body, while this process owns the eval record: restore, roll out, score, write."""
    record, output_root = life.record, Path(cfg.output_root)
    source_run = source_summary.get("run_id", source_record.path.name)
    if cfg.compilation_cache:  # the project's persistent XLA cache (isli.runs.jax_cache; ISLI_JAX_CACHE moves it)
        from isli.runs.jax_cache import enable_compilation_cache

        enable_compilation_cache()
    t0 = time.perf_counter()
    source = load_source(source_record, ev.seeds, ev.checkpoint)
    shown = log if cfg.progress else (lambda *_: None)  # progress=false: only the first and last lines

    def log_and_beat(line: str) -> None:  # the evaluation logs once per fit and per swarm size
        shown(line)
        if life.started:
            life.beat()

    from isli.evaluate.loop import Evaluation  # lazy: JAX and the estimator load only once a run is resolved

    evaluation = Evaluation(source, ev, record, log=log_and_beat)  # checks the envs before any rollout
    record.write_config({"run": str(cfg.run), "source_run": source_run, "output_root": str(output_root),
                         "eval": dataclasses.asdict(ev)})
    group = eval_identity(source_run, ev, drop=("num_agents",)) if ev.merge_parts else None
    life.start(
        run_id=eval_id, job_type="eval", experiment=ev.name, source_run=source_run,
        source_path=str(source_record.path.absolute()), arch=source.arch, preset=source.preset,
        created=previous.get("created", time.time()), machine=machine_description(), overrides=overrides,
        num_seeds=len(source.seeds), seeds=source.seeds, checkpoint=ev.checkpoint, num_agents=evaluation.ns, v_max=evaluation.vs,
        episodes_per_point=ev.episodes, episode_steps=evaluation.max_steps, dt=evaluation.dt,
        train_num_agents=source.train_num_agents, train_v_max=source.train_v_max,
        paper_accuracy=ev.paper_accuracy, merge_group=group, source_status=source_summary.get("status"))
    log(f"[eval] {eval_id}: {ev.name} on {source_run} ({source.arch}, {len(source.seeds)} seeds) -> {record.path}")
    episodes = evaluation.run()
    import pandas as pd

    from isli.evaluate.tables import conditions_summary, headline, primary_episodes, write_outputs

    kept = evaluation.recording
    posterior = pd.concat(kept.posterior_rows, ignore_index=True) if kept.posterior_rows else None
    write_outputs(record, ev, episodes, posterior, source.train_num_agents, source.train_v_max)
    if kept.meta is not None:
        (record.path / "meta.json").write_text(json.dumps(kept.meta, indent=2))
    n_bins = ev.estimator.calibration_bins
    return life.finish(wall_time_s=time.perf_counter() - t0, **headline(primary_episodes(episodes, ev), n_bins),
                       conditions=conditions_summary(episodes, n_bins), notes=evaluation.notes)


def other_posteriors_text(summary: dict) -> str:
    """The same episodes under each other posterior mode, for the headline: "; with mode=recursive: 71.0%, ECE 0.290"."""
    from isli.estimator.names import MODES

    return "".join(f"; eval.estimator.mode={m}: accuracy {summary[f'accuracy_{m}']:.1%}, ECE {summary[f'ece_{m}']:.3f}"
                   for m in MODES if summary.get(f"accuracy_{m}") is not None)


def print_headline(summary: dict, log=print) -> None:
    """The headline accuracy, then per env setting every prober beside chance, its oracle bound, the passive
    classifier and the paper (isli.evaluate.config.REFERENCES)."""
    from isli.evaluate.config import REFERENCES

    acc, ci = summary.get("accuracy"), summary.get("accuracy_ci") or [math.nan, math.nan]
    paper = summary.get("paper_accuracy")
    paper_text = f"paper {paper:.1%}" if paper is not None else "paper: no figure"
    log(f"[eval] {summary['run_id']}: accuracy {acc:.1%} (95% CI {ci[0]:.1%}-{ci[1]:.1%}, "
        f"{summary.get('episodes')} episodes), ECE {summary.get('ece'):.3f}, Brier {summary.get('brier'):.3f}; "
        f"{paper_text}{other_posteriors_text(summary)}")
    conditions = summary.get("conditions", [])
    for setting, repeat in dict.fromkeys((c["env_setting"], c["action_repeat"]) for c in conditions):
        same = [c for c in conditions if (c["env_setting"], c["action_repeat"]) == (setting, repeat)]
        refs = "; ".join(f"{REFERENCES[c['prober']]} ({c['prober']}) {c['accuracy']:.1%}"
                         + (f" (argmax q {c['argmax_accuracy']:.1%})" if c["prober"].startswith("oracle")
                            and c.get("argmax_accuracy") is not None else "")
                         for c in same if c["prober"] in REFERENCES)
        for c in same:
            if c["prober"] in REFERENCES:
                continue
            argmax = c.get("argmax_accuracy")
            argmax_text = f", argmax q {argmax:.1%}" if argmax is not None else ""
            log(f"[eval]   {c['prober']} / {setting} x{repeat}: {c['accuracy']:.1%} (CI {c['accuracy_ci'][0]:.1%}-"
                f"{c['accuracy_ci'][1]:.1%}{argmax_text}); chance {c['chance']:.1%}; "
                f"{refs or 'no reference prober run'}; {paper_text}")


# ------------------------------------------------------------------------------------------- the CLI
def record_path_for(cfg) -> Path:
    """The eval record folder a composed config will write (resolves the run; validates the grid)."""
    ev = typed_eval(cfg.eval)
    source = resolve_run(cfg.run, cfg.output_root)
    run_id = source.read_summary().get("run_id", source.path.name)
    return Path(cfg.output_root) / EVALS_DIR / f"{ev.name}-{eval_identity(run_id, ev)}"


def run_job_file(path: str | None, overrides: str = "") -> int:
    """`python -m isli.evaluate --job CONFIG.yaml`: one multirun job in a fresh process."""
    from omegaconf import OmegaConf

    from isli.runs.launch import missing_job_file

    if missing_job_file("isli.evaluate", path):
        return int(ExitCode.USAGE)
    from isli.evaluate.schema import EvaluateConfig

    register_eval_configs()
    cfg = OmegaConf.merge(OmegaConf.structured(EvaluateConfig), OmegaConf.load(path))
    return int(outcome(lambda: run_evaluation(cfg, overrides=overrides)))


def _run_in_fresh_process(cfg, overrides: str) -> None:
    """A multirun job: its config goes to the job folder and runs in a new interpreter (isli.runs.launch)."""
    from isli.config import to_container
    from isli.runs.launch import point_to_run, run_in_fresh_process

    job_dir = point_to_run(record_path_for(cfg), overrides)
    run_in_fresh_process(to_container(cfg), "isli.evaluate", overrides, job_dir / "eval_config.yaml", "eval")


def _hydra_main():
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from isli import CONF_DIR

    register_eval_configs()

    @hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="evaluate")
    def main(cfg) -> None:
        from omegaconf import OmegaConf

        from isli.runs.launch import task_overrides

        mark_task_started()
        overrides = task_overrides()
        if OmegaConf.is_missing(cfg, "run"):
            print("error: no run given: add run=RUN_ID or run=PATH/TO/outputs/runs/RUN_ID "
                  "(`python -m isli.runs --job-type train` lists them)", file=sys.stderr)
            sys.exit(ExitCode.USAGE)
        if HydraConfig.get().mode == RunMode.MULTIRUN:
            code = outcome(lambda: _run_in_fresh_process(cfg, overrides))
        else:
            code = outcome(lambda: run_evaluation(cfg, overrides=overrides))
        if code:
            leave(code)

    return main


def entry() -> None:
    """`python -m isli.evaluate` (isli/evaluate/__main__.py); `--job FILE` is the fresh process of a sweep job."""
    import logging

    logging.getLogger("absl").setLevel(logging.WARNING)
    from isli.runs.launch import job_arguments

    job = job_arguments(sys.argv)
    if job is not None:
        leave(run_job_file(*job))
    exit_with(hydra_exit(_hydra_main()))
