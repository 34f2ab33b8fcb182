# TD3 on Pendulum-v1: the check that our TD3 learns (benchmarks/pendulum_vs_sb3.py --algorithm td3).
#
# Sources: [zoo] rl-baselines3-zoo hyperparams/td3.yml, Pendulum-v1 entry (the
# same as its DDPG entry); [sb3] Stable-Baselines3 TD3 defaults; [ours] as
# pendulum.yaml.  SB3's TD3 expresses every value here identically.
env_id: Pendulum-v1
algorithm: td3
td3:
  hidden_sizes: [400, 300]        # [zoo] net_arch
  layer_norm: false               # [sb3] plain MlpPolicy
  critic_action_layer: 0          # [sb3] the critics take (obs, action) at their input
  final_layer_init: null          # [sb3] PyTorch's default init everywhere
  actor_lr: 0.001                 # [zoo] learning_rate (one rate for both)
  critic_lr: 0.001                # [zoo]
  batch_size: 256                 # [sb3] default
  buffer_size: 200000             # [zoo]
  gamma: 0.98                     # [zoo]
  tau: 0.005                      # [sb3] default
  obs_clip: null                  # [sb3] no clipping
  gradient_steps_per_env_step: 1.0  # [zoo] train_freq 1, gradient_steps 1
  noise_type: gaussian            # [zoo] noise_type normal
  noise_sigma: 0.1                # [zoo] noise_std, on the normalised action
  warmup: uniform                 # [sb3] uniform random actions before learning_starts
  warmup_steps: 10000             # [zoo] = learning_starts
  learning_starts: 10000          # [zoo]
  policy_delay: 2                 # [sb3] default (the paper's d = 2)
  target_policy_noise: 0.2        # [sb3] default (the paper's)
  target_noise_clip: 0.5          # [sb3] default (the paper's)
train:
  total_steps: 20000              # [zoo] n_timesteps
  eval_every: 5000                # [ours] four evaluations in a run
  eval_episodes: 10               # [ours]
  eval_seed: 10000                # [ours] fixed, independent of the training seed
  checkpoint_every: 10000         # [ours]
  seed: 0                         # [ours]
  torch_threads: 1                # [ours] tiny networks; the machine is shared
