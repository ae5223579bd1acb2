# The composition root of `python -m isli.train`. `arch` is deliberately NOT in the defaults:
# `+arch=NAME` appends a group that is absent, and a missing arch stops the program with the list of choices.
defaults:
  - base_config       # the typed schema (isli/config.py): unknown keys and wrong types fail here
  - _self_            # first, so that env/ppo/preset below override these root values
  - env: isli         # the swarm (set C); env=isli_set_a is the paper's push, env=isli_strong_leader set B
  - ppo: default      # the paper's PPO
  - logger: wandb     # wandb offline under the run folder; logger=none for local files only
  - curriculum: none  # training aids that fade into the trained env (conf/curriculum/); none = no aid
  - recipe: paper     # the training aids: paper (none) or identify (make train's; the cpu preset picks it)
  - preset: cpu       # sizes: cpu (default, 24M steps: about 4 h on 2 Xeon cores), cpu_n6, smoke (< 1 min), paper (GPU scale)
# +experiment=NAME composes experiments/NAME.yaml and +sweep=NAME composes sweeps/NAME.yaml:
# conf/experiment and conf/sweep are links to those top-level folders.

# Every root value (seed, num_seeds, output_root, resume, progress, wait, train.*) and its reason is the schema's
# (isli/config.py IsliConfig): this file states only the defaults list and the hydra node.

hydra:
  run:
    # unique per launch (time + random suffix), so two runs started in the same second never collide;
    # the run record itself lives in ${output_root}/runs/<config hash>
    dir: ${output_root}/hydra/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
  sweep:
    dir: ${output_root}/hydra/multirun/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
    subdir: ${hydra.job.num}
  job:
    name: train      # the command's name (the entry point is isli/train/__main__.py)
    chdir: false
  callbacks:
    sweep_summary:        # ends every multirun with a table of completed and failed jobs
      _target_: isli.runs.sweep_summary.SweepSummary
  help:                   # `python -m isli.train --help`
    app_name: isli.train
    template: |-
      python -m isli.train +arch=NAME [KEY=VALUE ...] [--wait]
      python -m isli.train -m +sweep=NAME [KEY=VALUE ...]        (a multirun: one fresh process per job)

      Trains a prober for interactive swarm leader identification with PPO (paper: policy.tex). A run is
      identified by a hash of its resolved config: the same command resumes it from its last checkpoint, or
      skips it once completed. Its record lands in ${output_root}/runs/<arch>-<hash>/ (config.yaml,
      summary.json with status and heartbeat, metrics.parquet, checkpoints/, run.log); python -m isli.runs lists them.

      Main overrides
        +arch=tgr|gat_ds_rn|gat_ds|ds   the encoder (required)
        preset=cpu|cpu_n6|smoke|paper   sizes: cpu (default: N = 15, 24M steps, about 4 h on 2 Xeon cores, with
                                        recipe=identify), cpu_n6 (N = 6, set A, minutes), smoke (< 1 min), paper
                                        (the paper's widths and 100M steps: a GPU)
        recipe=identify|paper           the training aids: identify (make train's: curriculum, leader head,
                                        imitation of an oracle, checkpoint selection) or paper (none)
        env=isli|isli_set_a|isli_strong_leader   contact model: set C (default), set A (the paper's push), set B
        curriculum=contact|none         training aids that fade into the trained env
        num_seeds=K                     K probers trained side by side in one program (vmap over seeds)
        seed=S  ppo.total_timesteps=T  env.num_agents=N  env.v_max=V  logger=none  output_root=DIR
        progress=false                  no bar and no progress lines, only the closing one (without a terminal,
                                        progress=true prints a line every train.progress_every_s seconds)
        --wait                          wait for a run folder another process holds, instead of exiting 4
        +sweep=grid_search|arch_comparison  with -m: the paper's Table I grid, or the encoder comparison

      Exit codes: 0 done, 1 the run failed (its record says why), 2 bad command line or config (nothing
      written), 3 a sweep in which some jobs failed, 4 the run folder is busy, 130 interrupted (Ctrl-C), 143
      terminated (SIGTERM); both leave the record `interrupted`, and the same command resumes.

      == Config groups ==
      $APP_CONFIG_GROUPS
      Show the composed config with --cfg job; Hydra's own flags with --hydra-help.
