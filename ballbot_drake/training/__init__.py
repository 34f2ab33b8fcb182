"""Off-policy learning for ballbot-drake, over gymnasium Box environments:
DDPG, TD3 and SAC, and any algorithm written to the same protocol.

Modules, read in this order:

- config.py          TrainingConfig (algorithm, ddpg / td3 / sac: their hyper-parameters,
                     train: TrainConfig, ...);
                     load_training_config(path)
- off_policy.py      OffPolicyAlgorithm: what the loops, checkpoints and policy
                     files call an algorithm by (act, update, state_dict, ...)
- ddpg.py            DDPG, an OffPolicyAlgorithm
- td3.py             TD3: twin critics, target smoothing, delayed actor updates
- sac.py             SAC: a squashed Gaussian, twin critics, a learned temperature
- algorithms.py      ALGORITHMS: name (the config's ``algorithm``) -> class
- noise.py           Gaussian and Ornstein-Uhlenbeck exploration noise; the warm-up
- replay.py          the replay buffer
- loop.py            train(config, run_dir): the run, top to bottom; it uses
  - envs.py            make_env, the training and evaluation environments
  - run.py             Run: what the step loops share (evaluation, checkpoints, logs,
                       the updates' credit, Ctrl-C)
  - sync_loop.py       the step loop in the loop's own env
  - pipelined_loop.py  train.async_env: the env stepped (and acting) in its process
  - worker_loop.py     train.env_workers: rounds over N env workers (workers.py)
  - evaluation.py      the fixed evaluation set, evaluate -> EvalResult
  - curriculum.py      curriculum.enabled: initial tilts at the policy's edge, per direction
  - logs.py            progress.csv, episodes.csv, tensorboard/, learning_curve.png
  - checkpoints.py     checkpoint.pt (save, load, resume), RunState
  - policy_io.py       policy.pt, best_policy.pt, actors/ (PolicyWriter)
  - errors.py          TrainingError
- ballbot.py         what the Ballbot envs add: registration, env_config, the task
                     (task.name: the paper's reward or the map's verdict), domain
                     randomisation, the canonical wedge's blend, symmetry augmentation

The networks (``ballbot_drake/networks.py``) and the saved-policy format
(``ballbot_drake/policy_file.py``) are the core's: ``PolicySystem`` loads
policies without this package.  The ``train`` and ``evaluate`` commands are
``ballbot_drake/cli/train.py``.

Speed options (paper_fast.yaml), the same algorithm:

- remote_env.py         train.async_env: the env stepped (and acting) in a child process
- numpy_actor.py        the actor's forward pass in NumPy, for that process
- explicit_backward.py  ddpg.explicit_backward: the update without autograd's graph
- ../allocator.py       train.env_allocator: tcmalloc (or jemalloc) in the env's process
"""
