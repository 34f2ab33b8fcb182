# paper.yaml with the speed options on (same algorithm; see docs/training.md,
# "Speed options"): fused Adam, the update's backward pass written out, and the
# env stepped in its own process, on a CPU of its own and with tcmalloc, while
# the agent learns.  Runs are not bit-for-bit those of paper.yaml.
#
# DDPG as the paper trained it (Zhou et al., Table I and Algorithm 1), as a residual on
# top of the LQR in BallbotRecovery-v0.
#
# Sources: [paper] Table I; [sb] stable-baselines (TF1) DDPG / LnMlpPolicy defaults,
# the library the paper used; [ours] our choice, with the reason.
env_id: BallbotRecovery-v0        # the recovery task; action = residual virtual-wheel speeds
ddpg:
  hidden_sizes: [64, 64]          # [sb] LnMlpPolicy: two layers of 64 ([paper]: "two fully
                                  #   connected MLPs with layer normalization")
  layer_norm: true                # [paper] [sb] LayerNorm before each ReLU
  critic_action_layer: 1          # [sb] the action joins after the critic's first layer
  final_layer_init: 0.003         # [sb] output layers in U(-3e-3, 3e-3): the residual
                                  #   starts near zero
  actor_lr: 0.0001                # [paper]
  critic_lr: 0.0001               # [paper]
  critic_l2: 0.00001              # [paper] "weight decay regularization"; applied as [sb]
                                  #   critic L2 (hidden weights only)
  batch_size: 128                 # [paper]
  buffer_size: 50000              # [paper]
  gamma: 0.99                     # [sb] default
  tau: 0.001                      # [sb] default
  obs_clip: 5.0                   # [sb] observation_range (-5, 5)
  gradient_steps_per_env_step: 0.5  # [sb] nb_train_steps 50 per nb_rollout_steps 100
  # Gaussian rather than OU: white noise around the LQR is zero-mean at every instant and
  # is filtered by the motors' speed loop, while OU noise (theta 0.15, dt 0.01) is a slowly
  # drifting offset of about 1.8 sigma that pushes the robot over for hundreds of steps,
  # drowning the controller.  TD3 (Fujimoto et al. 2018) also found uncorrelated Gaussian
  # noise as good as OU.  [ours]
  noise_type: gaussian            # [ours] see above (the paper does not say)
  noise_sigma: 0.2                # [ours] 20 % of the action amplitude
  noise_theta: 0.15               # [sb] OU default (unused with gaussian)
  noise_dt: 0.01                  # [sb] OU default (unused with gaussian)
  warmup: zero                    # [ours] residual RL (Johannink et al. 2019): LQR + zero
                                  #   residual + noise, not uniform actions
  warmup_steps: 5000              # [ours] 20 warm-up episodes of 250 steps (5 s at 50 Hz)
  learning_starts: 1000           # [ours] four episodes in the buffer before updating
  fused_adam: true                # [ours] speed: torch's single-kernel Adam
  explicit_backward: true         # [ours] speed: the update's backward pass written out,
                                  #   no autograd graph (the same gradients)
  critic_burn_in_steps: 2000      # [ours] the critic learns the LQR's value first, so the
                                  #   first actor gradients are not from a random critic
  wedge_blend: false              # [ours] unlike paper.yaml: the blend needs autograd and the
                                  #   loop's own env (explicit_backward and async_env here)
train:
  total_steps: 200000             # [ours] ~800 episodes; --steps overrides
  eval_every: 5000                # [ours]
  eval_episodes: 10               # [ours] unless the env provides eval_reset_options
  eval_seed: 10000                # [ours] fixed, independent of the training seed
  checkpoint_every: 10000         # [ours]
  seed: 0                         # [ours]
  async_env: true                 # [ours] speed: simulate while learning
  pin_cpus: true                  # [ours] speed: the loop and the env's process on CPUs of
                                  #   their own (Linux, 2+ CPUs; ignored otherwise)
  env_allocator: tcmalloc         # [ours] speed: the env's process with tcmalloc's malloc
                                  #   (apt-get install libtcmalloc-minimal4; without it, a
                                  #   warning and the system's malloc), same results
  torch_threads: 1                # [ours] tiny networks; the simulation dominates
