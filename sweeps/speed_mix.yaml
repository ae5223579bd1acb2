# @package _global_
# #27 item 3's measured aid for v_max 0.5, a departure from the paper, which trains at v 0.3 alone: make train's
# recipe (TGR, N = 15, 24M env steps) with the flock speed v_max of each of the 64 training envs fixed for the whole
# run and spread evenly over the surface's range 0.23-0.5 m/s (isli.train.curriculum.speed_mixture); the prober
# stays at 0.3 m/s. Why: trained at v 0.3 alone, three seeds read 20.2% at N = 19, v 0.5 against an oracle bound of
# 86.6% (results/README.md). Seeds 0-2 as separate runs into trained/speed_mix/, resumed or skipped as the arch
# sweep's are; their v 0.5 records are `python -m isli.evaluate +experiment=confidence_n19_fast run=RUN
# eval.checkpoint=midway`, read beside the v 0.3-only runs'.
# usage: python -m isli.train -m +sweep=speed_mix
defaults:
  - /arch: tgr
  - override /logger: none  # metrics.parquet holds every logged number
sweep_name: speed_mix
output_root: trained/speed_mix
curriculum:
  v_max_mix: [0.23, 0.5]  # the surface's speeds (eval generalization), the paper's training speed 0.3 among them
train:
  heldout_every_updates: 500  # as the arch sweep's: a probe at every kept checkpoint
  heldout_v_max: 0.5          # chosen: the probe watches the speed the aid is for (N = 19, v 0.5); the checkpoint
                              # selection (midway, N = 17) stays at the training v 0.3, so no test point is read
hydra:
  sweeper:
    params:
      seed: 0,1,2
