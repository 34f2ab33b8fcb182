# The project parameters (ballbot_drake/params.py, not a training config) of
# training/configs/paper_authors.yaml: BallbotRecovery-v0 as the authors' code
# set it up, as far as our env allows.  Use as a training run's env_config.
controller:
  residual_wedge_deg: null        # the robot's own frame, as the paper's (no canonical wedge)
episode:
  duration: 2.0                   # 100 steps of controller.residual_period (20 ms): the
                                  #   authors' 100-step episodes (their step's duration is
                                  #   not known to us; ours is 20 ms)
gym:
  reward_constant: 0.35           # the authors' code: r = 0.35 - |beta| (the paper: 0.7)
