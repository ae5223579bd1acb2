# @package _global_
# #12's v_max 0.5 option: a TGR prober trained at the flock speed it is scored at in confidence_n19_fast, with a
# prober twice the paper's speed. Why: at v_max 0.5 the flock outruns a 0.3 m/s prober, and no scripted oracle
# beats chance there (station keeping: 6.8% of 400 episodes at N = 19, chance 5.3%); at 0.6 m/s it reaches
# 89.0% (200 episodes) to 96.8% (400 episodes), with the recursion (results/former_env.md, section 0). N = 15 as in
# the default run; the held-out probe scores N = 19 at this speed.
# usage: python -m isli.train +experiment=fast_flock_train
#        python -m isli.evaluate +experiment=confidence_n19_fast run=RUN +eval.env.prober_v_max=0.6
defaults:
  - /arch: tgr
env:
  v_max: 0.5          # the flock speed of confidence_n19_fast (paper: 0.5 m/s at test)
  prober_v_max: 0.6   # chosen: the speed at which the station-keeping oracle identifies (89.0-96.8%, above)
train:
  heldout_v_max: 0.5  # the probe at the trained flock speed
notes: "#12 v_max 0.5 option: trained at v 0.5 with a 0.6 m/s prober"
