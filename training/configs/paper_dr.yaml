# The paper's DDPG (paper.yaml) on randomised robots: domain randomisation.
#
# Eight robots drawn once from the ranges below (uniform, seed 0); each
# training episode runs on one of them; evaluation stays on the nominal
# robot.  The controllers and the observation keep the nominal model.
# Ranges [ours]: +-20 % mass and centre of mass (the issue's target range),
# asRoBallet's floor friction U(0.6, 1.2) less its top (factors 0.67-1.2 of our
# 0.9: Drake's pair rule needs the rollers' friction above half the floor's),
# the rollers' 25 % either way, a current limit 25 % either way, gyro-like tilt noise up to
# 0.3 deg, and up to 4 ms (2 plant steps) of extra delay.
env_id: BallbotRecovery-v0
# The residual acts in the canonical wedge (controller.residual_wedge_deg,
# the default), as the nominal policy does.
env_config: examples/residual_wedge.yaml
ddpg:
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
train:
  total_steps: 40000
  eval_every: 5000
  eval_episodes: 10
  eval_seed: 10000
  checkpoint_every: 10000
  seed: 0
  torch_threads: 1
domain_randomization:
  variants: 8
  seed: 0
  body_mass: [0.8, 1.2]
  com_height: [0.8, 1.2]
  body_inertia: [0.8, 1.2]
  floor_friction: [0.67, 1.2]
  roller_friction: [0.75, 1.25]
  current_limit: [0.75, 1.25]
  tilt_noise_deg: [0.0, 0.3]
  delay_steps: [0, 2]
