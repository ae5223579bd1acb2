defaults:
  - /schema_curriculum@_here_
  - _self_
# Contact made easy early, the evaluated env (set C) from fade_fraction on. Chosen for set C, where
# a random prober rarely comes within 0.15 m of anyone (docs/design.md "The contact model"). The aids fade
# over the schema's fade_fraction, the first half of training.
r_p: 0.3             # m; chosen: set A's radius, where a random prober touches agents 2x more often
w_ld: 0.5            # 1/m; chosen: 10x the paper's LD weight, a dense pull toward the leader early on
prober_dist_min: 1.0 # m; chosen: spawn 1-2 m from the swarm centre early instead of 3-5 m
prober_dist_max: 2.0 # m
