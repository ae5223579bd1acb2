run: long_budget/runs/gat_ds-06b8fbeaac
source_run: gat_ds-06b8fbeaac
output_root: long_budget
eval:
  name: arch_comparison_n19
  num_agents:
  - 19
  v_max:
  - 0.3
  v_range:
  - 0.23
  - 0.5
  num_speeds: 12
  episodes: 1000
  seeds: null
  checkpoint: midway
  probers:
  - learned
  env_settings:
  - isli
  settings:
    isli: {}
    set_a:
      r_p: 0.3
      push_cap: null
    isli_strong_leader:
      w_L: 25.0
      K_La: 0.0
    obs_noise:
      obs_noise_std: 0.1
    sensing_radius:
      sensing_radius: 2.0
  env:
    max_steps: 2000
  action_repeat: 1
  batch_size: 64
  seed: 0
  paper_accuracy: 0.758
  merge_parts: false
  estimator:
    fit_num_agents:
    - 19
    fit_v_max: null
    fit_episodes: 512
    fit_action_repeat: 1
    evidence: conditional_logit
    feature: scaled
    time_scale: sqrt
    time_bins: 24
    grid_size: 96
    max_points: 4000
    bandwidth: null
    step_stride: 10
    epsilon: 0.001
    mode: snapshot
    temperature: 1.0
    fit_temperature: false
    threshold: 0.9
    calibration_bins: 10
  baselines:
    greedy: true
    passive_follow: true
    passive_standoff: 1.0
    sweep_dwell_s: 5.0
    motion_stride: 10
    motion_c: 1.0
  disconnect:
    hide_time_s: null
    num_hidden: 2
  record:
    posterior_num_agents:
    - 19
    posterior_episodes: 2
    trajectory: true
