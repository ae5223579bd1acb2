# The composition root of `python -m isli.train`. `arch` is deliberately NOT in the defaults:
# `+arch=NAME` appends a group that is absent, and a missing arch stops the program with the list of choices.
defaults:
  - base_config       # the typed schema (isli/config.py): unknown keys and wrong types fail here
  - _self_            # first, so that env/ppo/preset below override these root values
  - env: isli         # the swarm (set A); env=isli_strong_leader is set B
  - ppo: default      # the paper's PPO
  - logger: wandb     # wandb offline under the run folder; logger=none for local files only
  - curriculum: none  # training aids that fade into the trained env (conf/curriculum/); none = no aid
  - preset: cpu       # sizes: cpu (default, minutes on 2 cores), smoke (< 1 min), paper (GPU scale)
# +experiment=NAME composes experiments/NAME.yaml and +sweep=NAME composes sweeps/NAME.yaml:
# conf/experiment and conf/sweep are links to those top-level folders.

seed: 0                 # base PRNG seed; seed s of a run uses fold_in(PRNGKey(seed), s)
num_seeds: 1            # independent probers trained side by side in ONE compiled program (vmap over seeds)
sweep_name: null        # set by sweeps/*.yaml; groups runs in the index and in wandb
output_root: outputs    # where run records land (relative to the directory you launch from)
resume: true            # rerunning the same config resumes its run (identified by the config hash)
progress: true          # live progress bar
preset_name: cpu        # set by the preset file; recorded in every run record and figure

model:                  # widths of the prober network (the arch picks the encoder; presets set these)
  d_model: 32           # S5 width H (paper grid: 128, 256)
  n_layers: 2           # S5 layers (paper grid: 2, 4)
  ssm_size: 32          # S5 state size P (even: conjugate symmetry keeps P/2 modes)
  blocks: 1             # J blocks of the block-diagonal HiPPO-N initialisation
  hidden: 32            # per-node width of GAT/DS/RN
  gat_heads: 2          # GAT attention heads (hidden must divide by it)
  t2v_dim: 8            # Time2Vec channels of the step k
  head_hidden: 64       # actor and critic MLP width
  head_layers: 2        # actor and critic MLP depth
  leader_head: false    # beyond the paper: a head on y_k guessing the leader's offset, trained by ppo.leader_coef

train:
  updates_per_chunk: 10 # PPO updates per jitted chunk; progress, logging and checkpoints happen between chunks
  checkpoint_every_chunks: 1   # orbax checkpoint cadence, in chunks
  keep_checkpoints: 2   # checkpoints kept on disk

hydra:
  run:
    # unique per launch (time + random suffix), so two runs started in the same second never collide;
    # the run record itself lives in ${output_root}/runs/<config hash>
    dir: ${output_root}/hydra/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
  sweep:
    dir: ${output_root}/hydra/multirun/${now:%Y-%m-%d_%H-%M-%S}_${isli_uid:}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    sweep_summary:        # ends every multirun with a table of completed and failed jobs
      _target_: isli.sweep_summary.SweepSummary
