defaults:
  - base_curriculum
  - _self_
# No training aid: the prober trains in the env it is evaluated in.
fade_fraction: 0.5   # fraction of the updates over which aids fade (unused without aids)
r_p: null            # m, start value of r_p (null: no aid)
w_ld: null           # 1/m, start value of the LD penalty weight (null: no aid)
prober_dist_min: null  # m, start value of the prober's nearest spawn distance (null: no aid)
prober_dist_max: null  # m, start value of the prober's farthest spawn distance (null: no aid)
