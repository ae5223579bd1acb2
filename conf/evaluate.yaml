# The composition root of `python -m isli.evaluate +experiment=NAME run=RUN`. The typed schema is
# isli/evaluate/config.py (EvaluateConfig): a misspelt key or a wrong type fails at composition.
# Eval experiments (experiments/*.yaml with an `eval:` node) override the `eval` values below.
defaults:
  - base_evaluate     # the typed schema (isli/evaluate/config.py)
  - _self_

run: ???                # the trained run: its folder (outputs/runs/<id>) or its run id in the index under output_root
output_root: outputs    # where the index is searched and where eval records land (<output_root>/evals/<id>)
progress: true          # one log line per fit and per swarm size
wait: false             # an eval record held by another process: false refuses (exit 4), true waits (--wait)
compilation_cache: true # JAX's persistent cache (isli/runs/jax_cache.py; ISLI_JAX_CACHE moves or disables it): each eval
                        # runs in its own process, and one rollout program per N costs 20-40 s to compile on 2 CPU cores

eval:
  name: custom          # the experiment's name (experiments set it to their file's stem); the record folder starts with it
  num_agents: [15]      # swarm sizes N (int or list); one compile per N
  v_max: null           # agent speeds (float or list, m/s); null: num_speeds speeds spread evenly over v_range
  v_range: [0.23, 0.5]  # paper, sim_results.tex: v_max = [0.23, ..., 0.5] m/s
  num_speeds: 12        # chosen: 12 speeds over v_range when v_max is null
  episodes: 16          # test episodes per (N, v_max) point and trained seed (paper: 1000; chosen: CPU-sized)
  seeds: null           # trained seeds to evaluate (indices into the checkpoint's seed axis); null: all of them
  probers: [learned, oracle_station, motion_classifier]  # learned | random | passive | motion_classifier | scripted_sweep | motion_chaser | oracle_pursuit | oracle_station (isli/probers/scripted.py); the first is the headline, the oracle (upper bound) and the passive classifier stand beside it
  env_settings: [isli]  # env settings (names of `settings` below, or isli = the trained env); the first is the headline
  settings:             # env overrides per setting, applied on top of the trained run's env (DESIGN.md, last section)
    isli: {}            # the env the prober was trained in (set C, or whatever the run used)
    set_a:              # the paper's literal contact model (DESIGN.md set A): the unbounded 1/d push
      r_p: 0.3          # DESIGN.md set A: r_p 0.3 m
      push_cap: null    # the paper's eq. (force_model), no cap
    isli_strong_leader: # set B of DESIGN.md: a push on the leader moves the flock clearly
      w_L: 25.0         # DESIGN.md set B: w_L 25
      K_La: 0.0         # DESIGN.md set B: K_La 0
    obs_noise:          # noisy observed positions
      obs_noise_std: 0.1  # chosen: 0.1 m, a fifth of d_sep (0.5 m): blurs spacing and speed cues, keeps the flock's shape
    sensing_radius:     # the prober sees only nearby agents
      sensing_radius: 2.0 # chosen: 2 m, about twice the median flock radius (1.1 m at N=15): part of the flock is out of view
  env:                  # env overrides for every setting; N and v_max come from the grid
    max_steps: 2000     # the env's full 100 s episodes, whatever the training length (a 30 s training run is not
                        # tested on 30 s); experiments may lengthen them (disconnection: 3600)
  action_repeat: 1      # sim steps each action is held (int or list): 1 = the 20 Hz training rate, 4 = 5 Hz
  batch_size: 64        # envs per compiled call (the last call is padded); bounds memory, not results
  seed: 0               # base PRNG seed of the test and calibration episodes (disjoint key streams)
  paper_accuracy: null  # the paper's accuracy for this experiment, stored next to ours in the summary
  merge_parts: false    # true: every completed part of a multirun over eval.num_agents refreshes one merged record
  estimator:            # the Bayesian KDE leader estimator (isli/estimator/; paper policy.tex)
    fit_num_agents: [6, 10, 15, 19]  # paper: the KDE data come from "varying swarm sizes"; chosen sizes spanning 6..19
    fit_v_max: null     # speeds of the calibration episodes; null: the trained run's v_max (paper: sizes vary, speed not stated)
    fit_episodes: 32    # calibration episodes per (N, v_max) and trained seed (chosen: CPU-sized)
    fit_action_repeat: 1  # the likelihood is fitted at the 20 Hz training rate (zero-shot at other rates); null: the tested rate
    feature: scaled     # isli.estimator.features: N_vis x interaction share (one likelihood for every N)
    time_scale: sqrt    # isli.estimator.features: the time axis of the likelihood
    time_bins: 24       # isli.estimator.kde.fit_likelihood defaults
    grid_size: 96
    max_points: 4000    # KDE rows kept per class
    bandwidth: null     # null: Scott's rule
    step_stride: 10     # keep every 10th step in the KDE data (rows of one episode are strongly correlated)
    epsilon: 0.001      # uniform floor mass of each density
    temperature: 1.0    # scale on the per-step evidence; 1 = the paper's literal recursive Bayes update
    fit_temperature: false  # true: fit the temperature on half of the calibration episodes (the KDE on the other half)
    threshold: 0.9      # time to identification: the true leader's posterior stays above this (brief: 0.9)
    calibration_bins: 10  # equal-width confidence bins of the reliability table and the ECE
  baselines:            # isli/probers/ (registry.py builds each prober from these)
    greedy: false       # learned prober: false samples the trained stochastic policy (as in training), true takes the argmax
    passive_follow: true  # passive ghost follows the visible centroid (true) or stands still (false)
    passive_standoff: 1.0 # m, the passive ghost's distance to the visible centroid
    sweep_dwell_s: 5.0  # s, the sweep moves on to the next agent after this long (or once it touched it)
    motion_stride: 10   # steps between the positions the motion features difference (0.5 s at 20 Hz)
    motion_c: 1.0       # inverse L2 strength of the logistic regression (scikit-learn default)
  disconnect:           # agents lost from view mid-episode (paper, real_experiments.tex)
    hide_time_s: null   # s after the start; null: nobody is hidden
    num_hidden: 2       # paper: two followers; drawn per episode among the followers, never the leader
  record:               # episodes kept whole
    posterior_num_agents: [8]  # paper's robot figure used N=8; the smallest N of the grid when 8 is not in it
    posterior_episodes: 2      # posterior timelines kept per recorded N (the headline condition, first seed)
    trajectory: true    # trajectory.npz of the first recorded episode

hydra:
  run:
    dir: ${output_root}/hydra/eval/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
  sweep:
    dir: ${output_root}/hydra/eval-multirun/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
    subdir: ${hydra.job.num}
  job:
    name: evaluate      # the command's name (the entry point is isli/evaluate/__main__.py)
    chdir: false
  callbacks:
    sweep_summary:      # ends every multirun with a table of completed and failed jobs (reads run.json in each job folder)
      _target_: isli.runs.sweep_summary.SweepSummary
  help:                 # `python -m isli.evaluate --help`
    app_name: isli.evaluate
    template: |-
      python -m isli.evaluate run=RUN [+experiment=NAME] [KEY=VALUE ...] [--wait]

      Evaluates a trained prober: rolls out every prober of eval.probers in every env setting, fits the
      Bayesian KDE estimator of the leader on held-out episodes, and scores the posterior (accuracy with its
      Wilson interval, ECE, Brier, time to identification). Every learned number is printed beside chance,
      the oracle bound (oracle_station), the passive motion classifier and the paper's figure. The record
      lands in ${output_root}/evals/<experiment>-<hash>/ (episodes.parquet, accuracy.parquet, summary.json).

      Main overrides
        run=ID|PATH                      a run id in the index under output_root, or a run folder
                                         (the shipped prober: run=trained/runs/tgr-18e946ae1b)
        +experiment=confidence_n19|confidence_n19_fast|generalization|disconnection|control_rate_5hz|baselines
        eval.episodes=K  eval.num_agents=[N,...]  eval.v_max=[V,...]  eval.seeds=[0,...]
        eval.probers=[learned,oracle_station,motion_classifier,...]  eval.env_settings=[isli,set_a,...]
        progress=false  output_root=DIR
        --wait                           wait for an eval record another process holds, instead of exiting 4
      python -m isli.evaluate.every (make evaluate) runs every experiment on the best TGR run.

      Exit codes: 0 done, 1 the evaluation failed (its record says why), 2 bad command line or config
      (nothing written), 3 a multirun in which some jobs failed, 4 the record is busy, 130 interrupted.

      == Config groups ==
      $APP_CONFIG_GROUPS
