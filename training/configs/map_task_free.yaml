# map_task.yaml's DDPG on the compound over the LQR with the ball's position free
# (controller.residual_base: lqr_free, examples/residual_on_free_lqr.yaml), from the
# library controller's recoveries cloned (issue 30, demonstrations):
#
#   ballbot library clone --out clone/ --config examples/residual_on_free_lqr.yaml
#   ballbot train --config training/configs/map_task_free.yaml \
#       --set train.init_policy=clone/policy.pt --out runs/from_clone
#
# Without train.init_policy the actor starts near zero: the position-free LQR alone
# (95 % of the bound's area, docs/results.md), so a run from scratch learns on top of it.
# The task and the curriculum are map_task.yaml's; the actor acts from the first step
# (warmup: actor) and the critic learns for 10,000 updates before the actor moves.
env_id: BallbotRecovery-v0
env_config: examples/residual_on_free_lqr.yaml  # the compound over the position-free LQR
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
  warmup: actor                   # the clone acts from the start (plus noise)
  warmup_steps: 0
  learning_starts: 1000
  critic_burn_in_steps: 10000     # the critic learns the clone's value before the actor moves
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
