"""DDPG for ballbot-drake: a general DDPG over gymnasium Box environments.

Modules, read in this order:

- config.py       DDPGConfig, TrainConfig, TrainingConfig; load_training_config(path)
- noise.py        Gaussian and Ornstein-Uhlenbeck exploration noise
- replay.py       the replay buffer
- ddpg.py         Actor, Critic, soft_update, the DDPG agent
- loop.py         train(config, run_dir): the training loop, top to bottom; it uses
  - envs.py         make_env, the training and evaluation environments
  - evaluation.py   the fixed evaluation set, evaluate -> EvalResult
  - logs.py         progress.csv, episodes.csv, tensorboard/, learning_curve.png
  - checkpoints.py  checkpoint.pt (save, load, resume), policy.pt and best_policy.pt
  - errors.py       TrainingError
- policy_io.py    save_policy, load_policy -> Policy (the saved-policy file)
- cli.py          ``python -m ballbot_drake.training.cli``: the ``train`` and ``evaluate``
                  subcommands (ballbot_drake/cli/train.py) alone

Speed options (paper_fast.yaml), the same algorithm:

- remote_env.py         train.async_env: the env stepped (and acting) in a child process
- numpy_actor.py        the actor's forward pass in NumPy, for that process
- explicit_backward.py  ddpg.explicit_backward: the update without autograd's graph
- ../allocator.py       train.env_allocator: tcmalloc (or jemalloc) in the env's process
"""
