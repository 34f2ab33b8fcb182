"""The off-policy training loop: ``train(config, run_dir)``.

``train`` reads top to bottom like CleanRL's ddpg_continuous_action.py:

1. build the environments (a training one and a separate evaluation one);
2. seed everything from ``config.train.seed``;
3. build the algorithm (``config.algorithm``, training/algorithms.py) and
   the replay buffer (or restore them from a checkpoint);
4. loop over environment steps: act (warm-up action or actor + noise), step,
   store, update (``gradient_steps_per_env_step`` updates per step, after
   ``learning_starts``), evaluate every ``eval_every`` steps, and at
   an episode end log it and maybe checkpoint;
5. write the final checkpoint, ``policy.pt`` and ``policy.json``.

With ``curriculum.enabled`` each episode starts at the policy's recovery
edge in its direction, as the evaluations estimate it
(training/curriculum.py); the edges are in the checkpoint.

Step 4 is one of three step loops, by the run's mode: ``sync_loop`` (the
loop's own env), ``pipelined_loop`` (``train.async_env``: the env's own
process takes the step and computes its action, the loop sends each step's
orders one step ahead and does the updates meanwhile) or ``worker_loop``
(``train.env_workers``: rounds over N workers).  What they share
(evaluation, checkpoints, logs, the updates' credit, Ctrl-C) is ``run.Run``;
the algorithm is reached through ``off_policy.OffPolicyAlgorithm`` alone.

After every evaluation that beats the best so far (recovered fraction first,
mean return to break ties; mean return alone for envs without "recovered"),
the actor is also written to ``best_policy.pt`` and ``best_policy.json``.

Reproducibility: episode k of the run (k = 0, 1, ...) is reset with
``seed + k``; every random number comes from a generator whose state is in
the checkpoint.  Checkpoints are taken at episode ends, so a run resumed from
one continues exactly as if it had not stopped.

Ctrl-C: the loop finishes the environment step (and its updates) in hand,
saves a checkpoint and raises KeyboardInterrupt (a second Ctrl-C stops at
once).  The SIGINT handler that does this is put in place over any Python
handler for the run and the previous one put back after it
(``run.StopRequest``); a process that ignores SIGINT keeps ignoring it.  That
checkpoint, like the final one of a run whose last episode was cut by the
step budget, is mid-episode: a run resumed from it starts a new episode (the
next seed); the transitions already stored are kept.

Evaluation is deterministic (no noise) on a fixed set of episodes
(``evaluation``), before the first step (the untrained actor, whose output
is near zero: for a residual environment, the base controller alone) and
every ``eval_every`` steps.

Files in the run folder: checkpoint.pt, progress.csv (one row per
evaluation), episodes.csv (one row per training episode), learning_curve.png,
policy.pt, policy.json, best_policy.pt, best_policy.json, actors/ (with
``train.keep_evaluated_actors``: every evaluated actor), and tensorboard/
when torch.utils.tensorboard imports.
"""

import dataclasses
import os
import random
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ballbot_drake.training import pipelined_loop, sync_loop, worker_loop
from ballbot_drake.training.algorithms import algorithm_class
from ballbot_drake.training.ballbot import symmetry_augmentation, wedge_frame
from ballbot_drake.training.checkpoints import (
    CHECKPOINT,
    RunState,
    clear_run_dir,
    restore,
    starting_checkpoint,
)
from ballbot_drake.training.config import TrainingConfig
from ballbot_drake.training.curriculum import Curriculum
from ballbot_drake.training.envs import training_envs
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.evaluation import EvalResult, eval_episodes
from ballbot_drake.training.logs import RunLogs
from ballbot_drake.training.policy_io import PolicyWriter, start_from_policy
from ballbot_drake.training.replay import ReplayBuffer
from ballbot_drake.training.run import Run


@dataclass
class TrainResult:
    run_dir: Path
    steps: int
    episodes: int
    wall_time: float
    final_eval: EvalResult | None
    policy_path: Path | None
    losses: dict = field(default_factory=dict)


def train(config: TrainingConfig, run_dir, *, resume: bool = False, force: bool = False,
          progress: bool = True) -> TrainResult:
    """Trains ``config.algorithm`` as ``config`` says, in ``run_dir``; see the
    module docstring.

    ``resume``: continue ``run_dir/checkpoint.pt`` up to ``train.total_steps``.
    Without it an existing checkpoint in ``run_dir`` is an error unless
    ``force``.  Raises TrainingError for problems the user can fix; on
    KeyboardInterrupt saves a checkpoint of the current state and re-raises.
    """
    t = config.train
    cls = algorithm_class(config.algorithm)
    hp = getattr(config, cls.config_section)  # its hyper-parameters, e.g. config.ddpg
    run_dir = Path(run_dir)
    ckpt_path = run_dir / CHECKPOINT

    # 0. Check everything before writing anything.
    saved = starting_checkpoint(config, run_dir, resume=resume, force=force)

    # 1. Environments: one to train in, one to evaluate in (and the loop's CPU
    # under train.pin_cpus, set at the loop's start and undone at its end).
    env, eval_env, loop_cpu = training_envs(config)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    eval_set = eval_episodes(eval_env, t.eval_episodes, t.eval_seed)
    augment = symmetry_augmentation(hp.symmetry_augmentation, eval_env, config.env_id,
                                    cls.config_section)  # (in this process, same layout)
    try:  # the curriculum's bins: the evaluation set's directions (training/curriculum.py)
        curriculum = (Curriculum(config.curriculum, eval_set, t.seed)
                      if config.curriculum.enabled else None)
    except TrainingError:
        env.close()
        eval_env.close()
        raise

    # 2. Seeds: one seed drives every generator.
    if t.torch_threads > 0:
        torch.set_num_threads(t.torch_threads)
    random.seed(t.seed)
    np.random.seed(t.seed % 2**32)
    torch.manual_seed(t.seed)
    env.action_space.seed(t.seed)
    buffer_seed, noise_seed = np.random.SeedSequence(t.seed).spawn(2)

    # 3. Algorithm and replay buffer (fresh, or as they were), the logs, the clock.
    algorithm = cls(obs_dim, act_dim, env.action_space.low, env.action_space.high, hp,
                    noise_rng=np.random.default_rng(noise_seed),
                    canonical_frame=wedge_frame(env, hp.wedge_blend))
    buffer = ReplayBuffer(hp.buffer_size, obs_dim, act_dim, np.random.default_rng(buffer_seed))
    if saved is not None:
        state = restore(saved, algorithm, buffer, env)
        if curriculum is not None:
            curriculum.load_state_dict(saved.get("curriculum"))
    else:
        state = RunState()
        if t.init_policy:
            try:
                start_from_policy(algorithm, t.init_policy, config)
            except TrainingError:
                env.close()
                eval_env.close()
                raise
        if force:
            clear_run_dir(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    logs = RunLogs(run_dir, f"{cls.__name__} on {config.env_id}",
                   saved["logs"] if saved else None)
    state.start_clock()
    policies = PolicyWriter(run_dir, config, env)
    run = Run(config, algorithm, buffer, env, eval_env, eval_set, augment, state, logs,
              policies, ckpt_path, progress, curriculum)

    # 4. The step loop of the run's mode.
    if t.env_workers > 0:
        step_loop = worker_loop.run_steps
    elif t.async_env:
        step_loop = pipelined_loop.run_steps
    else:
        step_loop = sync_loop.run_steps
    result = None
    loop_affinity = os.sched_getaffinity(0) if loop_cpu is not None else None
    try:
        run.stop.install()
        if loop_cpu is not None:
            os.sched_setaffinity(0, {loop_cpu})
        if state.step == 0:  # the untrained actor: for a residual env, the base controller
            result = run.evaluate()
        result = step_loop(run) or result

        # 5. The end: a last evaluation, checkpoint, policy.
        if result is None or logs.last_evaluated_step() != state.step:
            result = run.evaluate(scheduled=False)
        else:  # evaluated at this step, but the last episode may have ended since
            logs.replot()
        run.checkpoint()
    except KeyboardInterrupt:
        run.checkpoint()
        run.bar.close()
        print(f"interrupted at step {state.step}: checkpoint saved to {ckpt_path} "
              "(a resumed run starts a new episode)", file=sys.stderr)
        raise
    finally:
        run.stop.restore()
        if loop_affinity is not None:
            os.sched_setaffinity(0, loop_affinity)
        run.bar.close()
        logs.close()
        env.close()
        eval_env.close()

    policy_path = policies.write("policy", algorithm, state,
                                 final_evaluation=dataclasses.asdict(result))
    return TrainResult(run_dir, state.step, state.episodes_done, state.wall_time(), result,
                       policy_path, losses=state.losses)
