hydra:
  run:
    dir: ${output_root}/hydra/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
  sweep:
    dir: ${output_root}/hydra/multirun/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: isli.train
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: "python -m isli.train +arch=NAME [KEY=VALUE ...] [--wait]\npython -m\
      \ isli.train -m +sweep=NAME [KEY=VALUE ...]        (a multirun: one fresh process\
      \ per job)\n\nTrains a prober for interactive swarm leader identification with\
      \ PPO (paper: policy.tex). A run is\nidentified by a hash of its resolved config:\
      \ the same command resumes it from its last checkpoint, or\nskips it once completed.\
      \ Its record lands in ${output_root}/runs/<arch>-<hash>/ (config.yaml,\nsummary.json\
      \ with status and heartbeat, metrics.parquet, checkpoints/, run.log); python\
      \ -m isli.runs lists them.\n\nMain overrides\n  +arch=tgr|gat_ds_rn|gat_ds|ds\
      \   the encoder (required)\n  preset=cpu|cpu_n6|smoke|paper   sizes: cpu (default,\
      \ the shipped prober's config: N = 15, set C, curriculum,\n                \
      \                  about an hour on 2 cores), cpu_n6 (N = 6, set A, minutes),\
      \ smoke (< 1 min),\n                                  paper (the paper's widths\
      \ and 100M steps: a GPU)\n  env=isli|isli_set_a|isli_strong_leader   contact\
      \ model: set C (default), set A (the paper's push), set B\n  curriculum=contact|none\
      \         training aids that fade into the trained env\n  num_seeds=K      \
      \               K probers trained side by side in one program (vmap over seeds)\n\
      \  seed=S  ppo.total_timesteps=T  env.num_agents=N  env.v_max=V  logger=none\
      \  output_root=DIR\n  progress=false                  no bar (without a terminal:\
      \ a line every train.progress_every_s seconds)\n  --wait                   \
      \       wait for a run folder another process holds, instead of exiting 4\n\
      \  +sweep=grid_search|arch_comparison  with -m: the paper's Table I grid, or\
      \ the encoder comparison\n\nExit codes: 0 done, 1 the run failed (its record\
      \ says why), 2 bad command line or config (nothing\nwritten), 3 a sweep in which\
      \ some jobs failed, 4 the run folder is busy, 130 interrupted.\n\n== Config\
      \ groups ==\n$APP_CONFIG_GROUPS\nShow the composed config with --cfg job; Hydra's\
      \ own flags with --hydra-help."
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath: []
  callbacks:
    sweep_summary:
      _target_: isli.runs.sweep_summary.SweepSummary
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.mode=RUN
    task:
    - +arch=tgr
    - seed=3
    - num_seeds=2
    - output_root=/work/main/trained/seeds
    - logger=none
    - progress=false
    - train.checkpoint_every_chunks=10
    - train.keep_checkpoints=20
  job:
    name: train
    chdir: false
    override_dirname: +arch=tgr,logger=none,num_seeds=2,output_root=/work/main/trained/seeds,progress=false,seed=3,train.checkpoint_every_chunks=10,train.keep_checkpoints=20
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /tmp/snap_run
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /tmp/snap_run/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/main/trained/seeds/hydra/2026-12-16_20-02-59_28ff4c
    choices:
      arch: tgr
      preset: cpu
      curriculum: contact
      logger: none
      ppo: default
      env: isli
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
