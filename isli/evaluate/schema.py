"""The typed Hydra schema of `python -m isli.evaluate`: every default of an evaluation and its reason, once.

conf/evaluate.yaml states only the defaults list and the hydra node; experiments/<eval>.yaml state what they
change. Registered in Hydra's ConfigStore by isli.evaluate.config.register_eval_configs, so a misspelt key or
a wrong type fails at composition. Imports nothing of JAX.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from omegaconf import MISSING, OmegaConf

from isli import CONF_DIR


def env_overlay(name: str) -> dict:
    """The env values conf/env/<name>.yaml changes (its `defaults` list dropped): an env group's overlay is
    the one home of its values, for training (env=<name>) and for an evaluation setting alike."""
    values = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / "env" / f"{name}.yaml"))
    values.pop("defaults", None)
    return values


def _settings() -> dict:
    return {
        "isli": {},  # the env the prober was trained in (set C, or whatever the run used)
        "set_a": env_overlay("isli_set_a"),  # docs/design.md set A: the paper's literal contact, the unbounded 1/d push
        "isli_strong_leader": env_overlay("isli_strong_leader"),  # docs/design.md set B: pushing the leader moves the flock
        # chosen: 0.1 m, a fifth of d_sep (0.5 m): blurs spacing and speed cues, keeps the flock's shape
        "obs_noise": {"obs_noise_std": 0.1},
        # chosen: 2 m, about twice the median flock radius (1.1 m at N=15): part of the flock is out of view
        "sensing_radius": {"sensing_radius": 2.0},
    }


@dataclass
class EstimatorConfig:
    """The Bayesian KDE leader estimator (isli/estimator/; paper policy.tex) and how its likelihood is fitted."""

    # paper: the KDE data come from "varying swarm sizes"; chosen sizes spanning 6..19
    fit_num_agents: List[int] = field(default_factory=lambda: [6, 10, 15, 19])
    # True: one likelihood per tested N, fitted at that N alone (fit_num_agents unused). The conditional logit
    # needs it: pooled over 6..19 it was under-confident at N = 19 (mean confidence 0.44 against 55.1% right)
    fit_per_num_agents: bool = False
    # speeds of the calibration episodes; None: the trained run's v_max (paper: sizes vary, speed not stated)
    fit_v_max: Optional[List[float]] = None
    fit_episodes: int = 32  # calibration episodes per (N, v_max) and trained seed (chosen: CPU-sized)
    # the likelihood is fitted at the 20 Hz training rate (zero-shot at other rates); None: the tested rate
    fit_action_repeat: Optional[int] = 1
    # the per-agent evidence g(t, x) of the posterior: "kde" = log f_L - log f_F of two KDEs (paper);
    # "conditional_logit" = g fitted to maximise the true leader's posterior (isli.estimator.logit)
    evidence: str = "kde"
    feature: str = "scaled"  # isli.estimator.features: N_vis x interaction share (one likelihood for every N)
    time_scale: str = "sqrt"  # isli.estimator.features: the time axis of the likelihood
    time_bins: int = 24  # isli.estimator.kde.fit_likelihood's time bins
    grid_size: int = 96  # and its feature grid
    max_points: int = 4000  # KDE rows kept per class
    bandwidth: Optional[float] = None  # None: Scott's rule
    step_stride: int = 10  # keep every 10th step in the KDE data (rows of one episode are strongly correlated)
    epsilon: float = 1.0e-3  # uniform floor mass of each density
    # the posterior (isli.estimator.posterior.posterior): "snapshot" = Bayes' rule on the cumulative counts q_{0:k}
    # with the fixed prior p(L_0), which counts each interaction once (tgr-a81e9c31f3, N = 19, v 0.3, five seeds:
    # 87.8%, ECE 0.038); "recursive" = the paper's literal scheme (policy.tex: "the posterior from the previous
    # timestep serves as the prior"), which re-counts the history at every step and ends at confidence 1 (ECE 0.29).
    # Every record also scores the other mode on the same episodes (columns *_recursive, summary accuracy_recursive).
    mode: str = "snapshot"
    temperature: float = 1.0  # scale on the per-step evidence; 1 = the paper's literal recursive Bayes update
    fit_temperature: bool = False  # True: fit the temperature on half of the calibration episodes, the KDE on the rest
    threshold: float = 0.9  # time to identification: the true leader's posterior stays above this (brief: 0.9)
    calibration_bins: int = 10  # equal-width confidence bins of the reliability table and the ECE


@dataclass
class BaselineConfig:
    """Options of the probers (isli/probers/registry.py builds each from these) and of the motion classifier."""

    # learned prober: the argmax action (chosen; the paper does not say): tgr-a81e9c31f3 at N = 19, set C, 64 episodes:
    # argmax q 90.6% greedy vs 6.2% sampled (its entropy, 3 nats, is noise at test time); False samples as in training
    greedy: bool = True
    passive_follow: bool = True  # the passive ghost follows the visible centroid (True) or stands still (False)
    passive_standoff: float = 1.0  # m, the passive ghost's distance to the visible centroid
    sweep_dwell_s: float = 5.0  # s, the sweep moves on to the next agent after this long (or once it touched it)
    motion_stride: int = 10  # steps between the positions the motion features difference (0.5 s at 20 Hz)
    motion_c: float = 1.0  # inverse L2 strength of the logistic regression (scikit-learn default)


@dataclass
class DisconnectConfig:
    """Agents lost from the prober's view mid-episode (paper, real_experiments.tex)."""

    hide_time_s: Optional[float] = None  # s after the start; None: nobody is hidden
    num_hidden: int = 2  # paper: two followers; drawn per episode among the followers, never the leader


@dataclass
class RecordConfig:
    """Which episodes are kept whole (posterior.parquet, trajectory.npz)."""

    posterior_num_agents: List[int] = field(default_factory=lambda: [8])  # paper's robot figure used N = 8; the
    # smallest N of the grid when 8 is not in it
    posterior_episodes: int = 2  # posterior timelines kept per recorded N (the headline condition, first seed)
    trajectory: bool = True  # trajectory.npz of the first recorded episode


@dataclass
class EvalConfig:
    """One evaluation experiment; `name` is the experiment file's stem."""

    name: str = "custom"  # the record folder and the figures find an experiment by this name
    num_agents: Any = field(default_factory=lambda: [15])  # swarm sizes N (int or list); one compile per N
    v_max: Any = None  # agent speeds (float or list, m/s); None: num_speeds speeds spread evenly over v_range
    v_range: List[float] = field(default_factory=lambda: [0.23, 0.5])  # paper, sim_results.tex: v_max 0.23 .. 0.5 m/s
    num_speeds: int = 12  # chosen: 12 speeds over v_range when v_max is None
    episodes: int = 16  # test episodes per (N, v_max) point and trained seed (paper: 1000; chosen: CPU-sized)
    seeds: Optional[List[int]] = None  # trained seeds to evaluate (indices into the checkpoint's seed axis); None: all
    # which parameters: "last" = the run's last checkpoint; an update count ("600") = that kept checkpoint; a
    # criterion of isli.train.select (validation, midway, heldout) = the checkpoint it chose per seed (select first)
    checkpoint: str = "last"
    # isli.probers.names.PROBERS: the first is the headline; the oracle (upper bound) and the passive classifier
    # stand beside it
    probers: List[str] = field(default_factory=lambda: ["learned", "oracle_station", "oracle_intercept",
                                                        "motion_classifier"])
    env_settings: List[str] = field(default_factory=lambda: ["isli"])  # names of `settings`; the first is the headline
    # env overrides per setting, applied on top of the trained run's env (docs/design.md "Whether the leader can be hidden")
    settings: Dict[str, Dict[str, Any]] = field(default_factory=_settings)
    # env overrides for every setting (N and v_max come from the grid): the env's full 100 s episodes, whatever the
    # training length (a 30 s training run is not tested on 30 s); experiments may lengthen them (disconnection: 3600)
    env: Dict[str, Any] = field(default_factory=lambda: {"max_steps": 2000})
    action_repeat: Any = 1  # sim steps each action is held (int or list): 1 = the 20 Hz training rate, 4 = 5 Hz
    batch_size: int = 64  # envs per compiled call (the last call is padded); bounds memory, not results
    seed: int = 0  # base PRNG seed of the test and calibration episodes (disjoint key streams)
    paper_accuracy: Optional[float] = None  # the paper's accuracy for this experiment, stored next to ours
    merge_parts: bool = False  # True: every completed part of a multirun over eval.num_agents refreshes one record
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    baselines: BaselineConfig = field(default_factory=BaselineConfig)
    disconnect: DisconnectConfig = field(default_factory=DisconnectConfig)
    record: RecordConfig = field(default_factory=RecordConfig)


@dataclass
class EvaluateConfig:
    """The root of `python -m isli.evaluate`."""

    run: str = MISSING  # the trained run: its folder (outputs/runs/<id>) or its run id in the index under output_root
    output_root: str = "outputs"  # where the index is searched and where eval records land (<output_root>/evals/<id>)
    progress: bool = True  # one log line per fit and per swarm size
    # JAX's persistent cache (isli/runs/jax_cache.py; ISLI_JAX_CACHE moves or disables it): each eval runs in its own
    # process, and one rollout program per N costs 20-40 s to compile on 2 CPU cores
    compilation_cache: bool = True
    wait: bool = False  # an eval record held by another process: False refuses (exit 4), True waits (--wait)
    eval: EvalConfig = field(default_factory=EvalConfig)
