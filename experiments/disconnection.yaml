# @package _global_
# Paper, real_experiments.tex "Robustness to Unexpected Observation Change" (Fig. disconnect_exp): a swarm
# of seven agents; two followers vanish from the prober's view 131 s into the episode, for good. The paper's
# leader posterior fell from 93% to 40.7% and recovered. Here in simulation, with per-episode hidden followers.
# usage: python -m isli.evaluate +experiment=disconnection run=RUN
eval:
  name: disconnection    # the record folder and the figures find it by this name
  num_agents: [7]        # paper: seven swarm robots
  v_max: [0.3]           # chosen: the training speed (the robots' speed is not given)
  episodes: 200          # chosen: enough for a recovery-time distribution on 2 CPU cores
  env:
    max_steps: 3600      # chosen: 180 s episodes, so the paper's 131 s lies inside them (training used 100 s)
    goal_dist_min: 40.0  # chosen: m; at 0.3 m/s the flock needs > 131 s to arrive, so episodes still run at 131 s
    goal_dist_max: 50.0  # chosen: m
  disconnect:
    hide_time_s: 131.0   # paper: disconnected 131 s after the start (of the schema's two followers; the paper hid
                         # agents 1 and 6, the leader was 0; here drawn among the followers per episode)
  estimator:
    fit_num_agents: [6, 7, 10, 15]  # chosen: sizes around the tested N = 7 and the training N = 15 (fitted without hiding)
  record:
    posterior_num_agents: [7]  # chosen: the only N; episodes still running at 131 s are preferred
    posterior_episodes: 3      # chosen: three timelines of the disconnection
