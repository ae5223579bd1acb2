"""Shared builders of the report tests (tests/test_report_plots.py, tests/test_report_figures.py): small synthetic
tables in the form the records hold (the contract the figures read), and a folder of synthetic runs."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest


DPI = 30


RNG = np.random.default_rng(0)


def make_metrics(archs=("ds", "tgr"), seeds=3, updates=6) -> pd.DataFrame:
    rows = []
    for a, arch in enumerate(archs):
        for seed in range(seeds):
            for u in range(updates):
                rows.append({"arch": arch, "run_id": f"r-{arch}", "update": u, "seed": seed,
                             "env_steps": (u + 1) * 1000, "episode_return": a * 10 + u + seed,
                             "episode_length": 100, "r_mli": 0.0, "r_ld": 0.0, "r_as": 0.0,
                             "leader_share": 0.1, "argmax_correct": 0.05 * seed, "episodes_done": 4,
                             "loss_total": 0.0, "loss_actor": 0.0,
                             "loss_value": 0.0, "entropy": 1.0, "approx_kl": 0.0,
                             "steps_per_sec": 1e4, "wall_time_s": float(u)})
    return pd.DataFrame(rows)


def make_surface(ns=(6, 10, 15, 19), vs=(0.23, 0.3, 0.5), seeds=2, probers=None) -> pd.DataFrame:
    """The learned prober's accuracy is 0.5 + 0.01 N; any other prober listed scores 1.0 (as the oracle nearly
    does), so a figure that mixes them in shows it."""
    rows = [{"num_agents": n, "v_max": v, "seed": s, "episodes": 10, "mean_return": 100 - n - 50 * v + s,
             "accuracy": 0.5 + 0.01 * n if p == "learned" else 1.0, "mean_confidence": 0.6,
             "mean_time_to_id_s": 20.0, "is_training_point": (n == 15 and v == 0.3),
             **({} if probers is None else {"prober": p, "env_setting": "isli"})}
            for p in (probers or ["learned"]) for n in ns for v in vs for s in range(seeds)]
    return pd.DataFrame(rows)


def make_episodes(experiment="confidence_n19", n=19, v=0.3, count=40, probers=("learned",),
                  settings=("isli",)) -> pd.DataFrame:
    rows = []
    for prober in probers:
        for setting in settings:
            for i in range(count):
                conf = float(RNG.uniform(0, 1))
                correct = bool(RNG.uniform() < conf)
                rows.append({"experiment": experiment, "prober": prober, "env_setting": setting,
                             "num_agents": n, "v_max": v, "seed": 0, "episode": i, "leader": 0,
                             "prediction": 0 if correct else 1, "confidence": conf, "correct": correct,
                             "episode_return": 1.0, "identified": correct,
                             "time_to_id_s": 10.0 if correct else float("inf")})
    return pd.DataFrame(rows)


def record_reliability(episodes: pd.DataFrame) -> pd.DataFrame:
    """reliability.parquet as an eval record writes it (isli.evaluate.tables.reliability), per experiment."""
    from isli.evaluate.tables import reliability

    return pd.concat([reliability(e.assign(action_repeat=1), 10).assign(experiment=name)
                      for name, e in episodes.groupby("experiment", sort=False)], ignore_index=True)


def make_posterior(experiment="generalization", sizes=(12, 8, 6), steps=20, hide_step=None,
                   hidden=(1, 6)) -> pd.DataFrame:
    rows = []
    for ep, n in enumerate(sizes):
        for k in range(steps):
            lead = min(0.9, 1.0 / n + 0.05 * k)
            if hide_step is not None and k >= hide_step:
                lead = max(0.3, lead - 0.4) if k == hide_step + 1 else lead
            for a in range(n):
                p = lead if a == 0 else (1 - lead) / (n - 1)
                visible = not (hide_step is not None and k >= hide_step and a in hidden)
                rows.append({"experiment": experiment, "episode": ep, "step": k, "time_s": k * 0.5,
                             "agent": a, "posterior": p, "is_leader": a == 0, "visible": visible})
    return pd.DataFrame(rows)


def make_trajectory(steps=30, n=7) -> dict:
    t = np.arange(steps)[:, None]
    base = np.stack([0.1 * t + RNG.normal(0, 0.3, (steps, n)), RNG.normal(0, 0.3, (steps, n))], axis=-1)
    return {"positions": base, "headings": RNG.uniform(-np.pi, np.pi, (steps, n)),
            "prober": np.concatenate([0.1 * t - 2.0, np.ones((steps, 1))], axis=1),
            "goal": np.array([12.0, 0.0]), "leader": np.array(2), "r_p": np.array(0.3),
            "dt": np.array(0.5)}


def titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes]


def assert_files(written, suffixes=(".png", ".pdf")):
    assert sorted(p.suffix for p in written) == sorted(suffixes)
    for p in written:
        assert p.is_file() and p.stat().st_size > 0, p


def run_folder(root: Path, run_id: str, files: dict, **row) -> dict:
    folder = root / run_id
    folder.mkdir(parents=True)
    for name, data in files.items():
        if isinstance(data, pd.DataFrame):
            data.to_parquet(folder / name)
        elif name.endswith(".npz"):
            np.savez(folder / name, **data)
        else:
            (folder / name).write_text(json.dumps(data))
    paper = {"paper_accuracy": row.pop("paper_accuracy")} if "paper_accuracy" in row else {}  # as eval summaries carry it
    (folder / "summary.json").write_text(json.dumps({"machine": "2-core CPU", **paper}))
    base = {"run_id": run_id, "job_type": "eval", "sweep": None, "arch": "tgr", "status": "completed",
            "overrides": "", "env_steps": 1000, "wall_time_s": 1.0, "final_return": 1.0,
            "path": str(folder), "num_seeds": 2, "preset": "cpu", "experiment": None, "source_run": "t1",
            "ppo.clip_eps": 0.2, "ppo.ent_coef": 0.01, "model.d_model": 128, "model.n_layers": 2}
    return {**base, **row}


@pytest.fixture
def runs_root(tmp_path) -> tuple[Path, pd.DataFrame]:
    root = tmp_path / "outputs"
    aids = {"env": {"num_agents": 15}, "curriculum": {"fade_fraction": 0.5, "r_p": 0.3},
            "ppo": {"leader_coef": 1.0, "imitation_coef": 1.0}}
    rows = [run_folder(root, f"a-{arch}", {"metrics.parquet": make_metrics(archs=(arch,)), "config.yaml": aids},
                 job_type="train", sweep="arch_comparison", arch=arch) for arch in ("ds", "tgr")]
    rows.append(run_folder(root, "g0", {"metrics.parquet": make_metrics(archs=("tgr",))}, job_type="train",
                     sweep="grid_search"))
    rows.append(run_folder(root, "g1", {}, job_type="train", sweep="grid_search", status="failed", **{"ppo.clip_eps": 0.3}))
    post = make_posterior()
    disc = make_posterior("disconnection", sizes=(7,), hide_step=10)
    rows += [
        run_folder(root, "e-gen", {"surface.parquet": make_surface(probers=("learned", "oracle_station")),
                             "posterior.parquet": post,
                             "trajectory.npz": make_trajectory(),
                             "meta.json": {"experiment": "generalization", "num_agents": 15, "v_max": 0.3,
                                           "hide_time_s": None, "hidden_agents": []}},
             experiment="generalization"),
        run_folder(root, "e-c19", {"episodes.parquet": make_episodes("confidence_n19"),
                             "reliability.parquet": record_reliability(make_episodes("confidence_n19")),
                             "config.yaml": {"eval": {"estimator": {"mode": "recursive"}}}},
             experiment="confidence_n19", paper_accuracy=0.758),
        run_folder(root, "e-c19f", {"episodes.parquet": make_episodes("confidence_n19_fast", v=0.5),
                              "reliability.parquet": record_reliability(make_episodes("confidence_n19_fast", v=0.5))},
             experiment="confidence_n19_fast"),
        run_folder(root, "e-disc", {"posterior.parquet": disc,
                              "meta.json": {"experiment": "disconnection", "num_agents": 7, "v_max": 0.3,
                                            "hide_time_s": 5.0, "hidden_agents": [1, 6]}},
             experiment="disconnection"),
        run_folder(root, "e-base", {"episodes.parquet": make_episodes("baselines", n=15, count=10,
                                                                 probers=("learned", "random"),
                                                                 settings=("isli", "obs_noise"))},
             experiment="baselines"),
    ]
    return root, pd.DataFrame(rows)
