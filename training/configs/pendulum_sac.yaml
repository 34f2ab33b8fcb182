# SAC on Pendulum-v1: the check that our SAC learns (benchmarks/pendulum_vs_sb3.py --algorithm sac).
#
# Sources: [zoo] rl-baselines3-zoo hyperparams/sac.yml, Pendulum-v1 entry
# (n_timesteps 20000, learning_rate 1e-3, the rest SB3's defaults); [sb3]
# Stable-Baselines3 SAC defaults; [ours] as pendulum.yaml.  One difference from
# SB3: its first learning_starts (100) steps are uniform random actions; ours
# are the untrained policy's samples (SAC explores by its own policy).
env_id: Pendulum-v1
algorithm: sac
sac:
  hidden_sizes: [256, 256]        # [sb3] default net_arch
  layer_norm: false               # [sb3] plain MlpPolicy
  critic_action_layer: 0          # [sb3] the critics take (obs, action) at their input
  final_layer_init: null          # [sb3] PyTorch's default init everywhere
  actor_lr: 0.001                 # [zoo] learning_rate (actor, critics and temperature)
  critic_lr: 0.001                # [zoo]
  batch_size: 256                 # [sb3] default
  buffer_size: 1000000            # [sb3] default
  gamma: 0.99                     # [sb3] default
  tau: 0.005                      # [sb3] default
  obs_clip: null                  # [sb3] no clipping
  gradient_steps_per_env_step: 1.0  # [sb3] train_freq 1, gradient_steps 1
  learning_starts: 100            # [sb3] default
  ent_coef: 1.0                   # [sb3] ent_coef "auto": learned, from 1.0
  learn_ent_coef: true            # [sb3]
  target_entropy: null            # [sb3] "auto": -act_dim
  target_update_interval: 1       # [sb3] default
train:
  total_steps: 20000              # [zoo] n_timesteps
  eval_every: 5000                # [ours] four evaluations in a run
  eval_episodes: 10               # [ours]
  eval_seed: 10000                # [ours] fixed, independent of the training seed
  checkpoint_every: 10000         # [ours]
  seed: 0                         # [ours]
  torch_threads: 1                # [ours] tiny networks; the machine is shared
