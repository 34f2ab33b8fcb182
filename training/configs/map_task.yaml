# The paper's DDPG (paper.yaml) on a task aligned with the recovery map (issue 30):
# an episode scores what a map cell scores, and its initial tilt is drawn at the
# current policy's recovery edge in its direction.  Not in the paper.
#
# - task map: +1 if the episode (episode.duration, 5 s, the map's default length)
#   ends not fallen and upright (beta below episode.recovered_angle_deg, 3 deg: a
#   map cell's "recovered"), -1 on a fall (which ends it), plus a shaping that sums
#   to -tilt_cost x the episode's mean |beta| in rad (at most 0.61 with tilt_cost 1,
#   typically a few hundredths): docs/training.md, "Tasks".
# - curriculum: the directions binned by the evaluation set's 12 alphas; each
#   evaluation (every eval_every steps, and the LQR alone at step 0) sets each
#   bin's edge midway between its largest recovered beta and the next evaluated
#   one; an episode's beta is uniform within half_width_deg of its bin's edge.
#
# Select TD3 or SAC with --algorithm td3 / sac: their sections below (the task and
# the curriculum are the same for every algorithm).  [ours] unless marked.
env_id: BallbotRecovery-v0
task:
  name: map
  success_reward: 1.0             # a map cell "recovered"
  fall_cost: 1.0                  # a map cell "fell"
  tilt_cost: 1.0                  # the shaping: small against the verdict
curriculum:
  enabled: true
  source: evaluation              # the edges from the loop's own evaluations
  half_width_deg: 2.0             # beta in [edge - 2, edge + 2]: covers the gaps of the
                                  #   evaluation's betas (8, 11, 13, 15 deg)
  beta_range_deg: [1.0, 30.0]
  initial_edge_deg: 11.0          # (used only where a bin has had no evaluation yet)
  base_fraction: 0.2              # a fifth of the episodes from the env's own draw
                                  #   (4-18 deg), to keep the easy tilts in the buffer
ddpg:                             # paper.yaml's values ([paper], [sb]; see there)
  hidden_sizes: [64, 64]
  layer_norm: true
  critic_action_layer: 1
  final_layer_init: 0.003
  actor_lr: 0.0001
  critic_lr: 0.0001
  critic_l2: 0.00001
  batch_size: 128
  buffer_size: 50000
  gamma: 0.99
  tau: 0.001
  obs_clip: 5.0
  gradient_steps_per_env_step: 0.5
  noise_type: gaussian
  noise_sigma: 0.2
  warmup: zero
  warmup_steps: 5000
  learning_starts: 1000
  critic_burn_in_steps: 2000
  wedge_blend: true
td3:                              # --algorithm td3: Stable-Baselines3's TD3, with
  warmup: zero                    #   paper.yaml's residual warm-up (LQR + zero residual
  warmup_steps: 5000              #   + noise; uniform actions would drown the LQR)
  learning_starts: 1000
  noise_type: gaussian
  noise_sigma: 0.2                # as ddpg's (td3.wedge_blend left off: checked whatever
                                  #   the algorithm, it would refuse --workers for ddpg too)
sac:                              # --algorithm sac: Stable-Baselines3's SAC (it explores
  learning_starts: 1000           #   by its own Gaussian from the start; no wedge blend)
train:
  total_steps: 200000             # --steps overrides
  eval_every: 5000
  eval_episodes: 10               # (the env's evaluation set: 12 alphas x 4 betas)
  eval_seed: 10000
  checkpoint_every: 10000
  seed: 0
  torch_threads: 1
