defaults:
  - base_ppo
  - _self_

lr: 3.0e-4              # Adam step size (chosen: the PureJaxRL/CleanRL default for PPO)
anneal_lr: true         # linear decay of the learning rate to 0 over training
num_envs: 64            # parallel envs per seed (presets override)
num_steps: 128          # rollout length T per update = S5 training sequence length
total_timesteps: 2000000  # env steps per seed (presets override)
update_epochs: 4        # PPO epochs per update
num_minibatches: 4      # minibatches per epoch, split over envs so that sequences stay whole
gamma: 0.99             # discount
gae_lambda: 0.95        # GAE lambda
clip_eps: 0.2           # surrogate clip ratio (paper Table I: 0.2 or 0.3; 0.2 won)
clip_value: true        # clip the value loss like the surrogate
vf_coef: 0.5            # value-loss weight
ent_coef: 0.01          # entropy bonus (paper Table I: 0.01 or 0.02; 0.01 won)
max_grad_norm: 10.0     # global gradient-norm clip (chosen, measured: at PureJaxRL's 0.5 the critic's large
                        # gradients used up the clip and the policy barely moved, approx KL ~1e-6 per update)
bootstrap_truncation: true  # at a time-limit truncation, bootstrap with V(final obs) instead of 0
bootstrap_lost: true    # chosen (beyond the paper): also bootstrap when the prober strays past term_dist;
                        # with a zero value there, leaving the swarm at once is the cheapest policy
leader_coef: 0.0        # beyond the paper: weight of the auxiliary loss that trains model.leader_head to guess the
                        # leader's offset (m^2); privileged labels while training only; 0 = the paper's PPO
imitation_coef: 0.0     # beyond the paper: weight of the cross-entropy between the policy and the action of the
                        # station-keeping oracle (isli/probers/scripted.py) at every visited state, a privileged teacher
                        # while training only (the evaluated prober acts on its observation); 0 = the paper's PPO
reward_scale: 1.0       # beyond the paper: PPO learns from the env's reward times this (the value in those units; logged
                        # returns stay the env's). The value clip (clip_eps, in value units) and the gradient clip assume O(1)
                        # values; at N = 15 the paper's reward gives value losses of 300-1200 (run tgr-ee8a717546)
stagger_starts: false   # beyond the paper: each env's first episode ends at a random step, so that the envs run out of
                        # phase; without it every env resets at the same update and each batch holds one phase of the episode
