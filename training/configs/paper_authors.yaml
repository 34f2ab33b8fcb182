# DDPG as the authors' code trained it (stable-baselines DDPG with OU noise), as far
# as our code allows: the paper's Table I (paper.yaml) with the code's reward
# (0.35 - |beta|), 100-step episodes and OU noise whose sigma is annealed from 0.3
# to 0 in steps of the run (ddpg.noise_schedule).
#
# Sources: [code] the authors' code, as issue 30 reports it; [paper] Table I; [sb]
# stable-baselines (TF1) DDPG defaults; [ours] our choice, with the reason.
#
# What differs from the authors' setup: our env is a Drake model of our robot with
# our LQR under the residual, a 20 ms action period (100 steps = 2 s; theirs is
# not known to us) and our action amplitude (gym.action_amplitude, 20 rad/s); the
# initial tilts are ours (gym.reset_beta_*_deg: 4-18 deg, uniform alpha); the
# observation has the ball's velocity besides the paper's state (docs/gym.md);
# updates are 0.5 per env step, one at a time, where stable-baselines does 50
# after each 100 rollout steps; sigma changes at exactly the listed steps (how the
# code switched it is not known to us); the evaluation is ours (a fixed grid of
# tilts, deterministic), and its "recovered" is judged at the end of the 2 s
# episode, not of the map's 5 s.
env_id: BallbotRecovery-v0
env_config: training/configs/paper_authors_env.yaml  # [code] 0.35 - |beta|, 100-step
                                  #   episodes; [paper] the robot's own frame
task:
  name: paper                     # [paper] [code] the per-step reward c - |beta|
ddpg:
  hidden_sizes: [64, 64]          # [sb] LnMlpPolicy
  layer_norm: true                # [paper] [sb]
  critic_action_layer: 1          # [sb]
  final_layer_init: 0.003         # [sb]
  actor_lr: 0.0001                # [paper]
  critic_lr: 0.0001               # [paper]
  critic_l2: 0.00001              # [paper]
  batch_size: 128                 # [paper]
  buffer_size: 50000              # [paper]
  gamma: 0.99                     # [sb]
  tau: 0.001                      # [sb]
  obs_clip: 5.0                   # [sb] observation_range (-5, 5)
  gradient_steps_per_env_step: 0.5  # [sb] nb_train_steps 50 per nb_rollout_steps 100
  noise_type: ou                  # [code] OrnsteinUhlenbeckActionNoise
  noise_sigma: 0.3                # [code] sigma 0.3 at the start
  noise_theta: 0.15               # [sb] OU default
  noise_dt: 0.01                  # [sb] OU default
  noise_schedule:                 # [code] [step, sigma]: 0.1 from 150,000 steps, ...,
    - [150000, 0.1]               #   none from 750,000
    - [300000, 0.05]
    - [450000, 0.03]
    - [600000, 0.01]
    - [750000, 0.0]
  warmup: actor                   # [sb] no warm-up: the actor plus noise from the start
  warmup_steps: 0                 # [sb]
  learning_starts: 100            # [sb] the first updates after the first 100 rollout steps
  critic_burn_in_steps: 0         # [sb] none
  wedge_blend: false              # [paper] the robot's frame: no wedge to blend across
train:
  total_steps: 800000             # [ours] past the schedule's last change (the code's run
                                  #   length is not known to us); --steps overrides
  eval_every: 10000               # [ours]
  eval_episodes: 10               # [ours] unless the env provides eval_reset_options
  eval_seed: 10000                # [ours]
  checkpoint_every: 10000         # [ours]
  seed: 0                         # [ours]
  torch_threads: 1                # [ours]
