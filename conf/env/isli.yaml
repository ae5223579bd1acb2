defaults:
  - base_env
  - _self_
# The iSLI swarm, parameter set C: set A (DESIGN.md "What a simulation of this model showed"), a cohesive
# flock that reaches its goal, with the bounded push of DESIGN.md "What the contact model allows".
# env=isli_set_a is the paper's literal 1/d push (r_p 0.3, no cap). Schema: isli/env/config.py EnvConfig; table: isli/env/PARAMS.md.

num_agents: 15              # N, agents; paper "Comparison with Baseline Models" (training N = 15)
num_substeps: 4             # Euler substeps per policy step, -; chosen: Set A, dt/4 = 12.5 ms keeps the 1/d push stable
forces: by_hand             # -, -; chosen: -grad E derived by hand (isli/env/energy.py), tested equal to jax.grad ("autodiff", the reference) to 1e-5
leader_rule: boid           # -, -; chosen: DESIGN "What worked better" (boid leader); "paper" = literal leader law
v_max: 0.3                  # v_max, m/s; paper eq. (flock_dynamics), value from "Comparison with Baseline Models"
w_coh: 2.0                  # w_coh, -; paper eq. (cohesion_energy), value chosen: Set A
w_al: 2.3                   # w_al, -; paper eq. (align_energy), value chosen: Set A
w_sep: 1.0                  # w_sep, -; paper eq. (avoid_energy), value chosen: Set A
d_coh: 2.2                  # d_coh, m; paper eq. (com_disp) (neighbourhood), value chosen: Set A
d_al: 1.8                   # d_al, m; paper eq. (align_energy), value chosen: Set A
d_sep: 0.5                  # d_sep, m; paper eq. (avoid_energy), value chosen: Set A
alpha: 3.0                  # alpha, -; paper eqs. align_energy/avoid_energy, value chosen: Set A
w_L: 12.0                   # w_L, -; paper eq. (com_disp) (w_L > w_F), value chosen: Set A
w_F: 1.0                    # w_F, -; paper "Graph Edges", chosen: 1 makes eq. (com_disp) the paper's plain neighbour sum
K_p: 0.5                    # K_p, 1/s; paper eq. (leader) law, value chosen: Set A
K_i: 0.1                    # K_i, 1/s^2; paper eq. (leader) law, value chosen: Set A
K_La: 0.75                  # K_La, 1/s; paper eq. (leader) law, value chosen: Set A
w_goal: 9.0                 # w_goal, -; chosen: DESIGN boid leader's goal-steering heading energy, Set A
r_p: 0.15                   # r_p, m; paper eqs. prober_neigh/counting, value chosen: set C, oracle leader share 0.89-0.97 vs <= 0.46 at 0.3 (DESIGN.md)
push_cap: 0.5               # largest push speed / v_max, -; chosen (beyond the paper): set C, a 0.3 m/s prober cannot shove at 1/d = 6.7 m/s; contact is sustained (DESIGN.md); null = the paper's push
dt: 0.05                    # dt, s; paper "Robot Experiments" (policy at 20 Hz in simulation)
prober_v_max: 0.3           # max |v_p| per axis, m/s; paper "Action space" (-0.3..0.3 in 0.05 steps)
max_steps: 2000             # K, steps; chosen: Set A, 100 s lets the flock reach a 8-15 m goal (median ~50 s)
term_dist: 10.0             # termination distance, m; chosen: prober this far from the centroid has left (paper eq. (ld_rew) bound); also the NRP scale
goal_tol: 1.0               # m; chosen: Set A, episode ends when the flock centre is this close to the goal
spawn_radius: 0.8           # m; chosen: Set A, swarm disc radius at 15 agents (scaled by sqrt(N/15))
spawn_ref_agents: 15.0      # agents; chosen: the N at which the disc radius is spawn_radius (constant density)
spawn_heading_spread: 0.7853981633974483  # rad; chosen: headings = goal bearing +- pi/4, so no agent starts with a tell-tale U-turn
goal_dist_min: 8.0          # m; chosen: Set A, goal 8-15 m from the swarm centre
goal_dist_max: 15.0         # m; chosen: Set A
prober_dist_min: 3.0        # m; chosen: prober spawns 3-5 m from the swarm centre, outside r_p yet well inside term_dist
prober_dist_max: 5.0        # m; chosen: see prober_dist_min
prober_bearing_spread: 0.7853981633974483  # rad; chosen: prober spawns ahead of the flock (goal bearing +- pi/4): at equal top speeds a prober behind the flock never catches it (measured)
w_mli: 2.0                  # MLI weight, -; paper eq. (reward_total)
w_ld: 0.05                  # LD weight, 1/m; paper eq. (reward_total)
w_as: 0.05                  # AS weight, s/m; paper eq. (reward_total)
mask_factor: 0.25           # 1_d when the leader distance grew, -; paper eq. (mli_rew)
obs_noise_std: 0.0          # m; chosen: Gaussian noise on observed positions, 0 = the paper's noiseless prober
sensing_radius: null        # m; chosen: the prober sees agents within it, null = every agent (the paper)
hide_step: -1               # step; chosen: from this step on hide_agents vanish from view (paper disconnection test), -1 = never
hide_agents: ""             # agent indices, e.g. "1,6"; chosen: the agents lost in the disconnection test, "" = none
