"""The DDPG training loop: ``train(config, run_dir)``.

``train`` reads top to bottom like CleanRL's ddpg_continuous_action.py:

1. build the environments (a training one and a separate evaluation one);
2. seed everything from ``config.train.seed``;
3. build the agent and the replay buffer (or restore them from a checkpoint);
4. loop over environment steps: act (warm-up action or actor + noise), step,
   store, update (``gradient_steps_per_env_step`` updates per step, after
   ``learning_starts`` steps), evaluate every ``eval_every`` steps, and at
   an episode end log it and maybe checkpoint;
5. write the final checkpoint, ``policy.pt`` and ``policy.json``.

The pieces it uses, each in its module: ``envs`` (make_env, the training and
evaluation envs), ``evaluation`` (the fixed evaluation set, EvalResult),
``logs`` (progress.csv, episodes.csv, tensorboard/, learning_curve.png) and
``checkpoints`` (checkpoint.pt, resume, policy.pt and best_policy.pt); the
names they define that this module used to are importable from here too.

With ``train.async_env`` step 4 is pipelined: the env's own process takes
the step and computes its action (``remote_env``), the loop sends each
step's orders one step ahead and does the updates meanwhile.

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
handler for the run and the previous one put back after it (``_StopRequest``);
a process that ignores SIGINT keeps ignoring it.  That checkpoint, like the
final one of a run whose last episode was cut by the step budget, is
mid-episode: a run resumed from it starts a new episode (the next seed); the
transitions already stored are kept.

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
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ballbot_drake.training.checkpoints import (
    ACTORS_DIR,
    CHECKPOINT,
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    PolicyWriter,
    RunState,
    checkpoint_config,
    clear_run_dir,
    read_checkpoint,
    restore,
    save_checkpoint,
    starting_checkpoint,
)
from ballbot_drake.training.config import TrainingConfig
from ballbot_drake.training.ddpg import DDPG, numpy_actor
from ballbot_drake.training.envs import (
    check_spaces,
    env_attr,
    make_env,
    symmetry_augmentation,
    training_envs,
)
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.evaluation import EvalResult, eval_episodes, evaluate
from ballbot_drake.training.logs import (
    EPISODE_FIELDS,
    PROGRESS_FIELDS,
    CsvLog,
    RunLogs,
    StepRate,
    plot_learning_curve,
    scalar_info,
)
from ballbot_drake.training.noise import plan_action
from ballbot_drake.training.replay import ReplayBuffer

__all__ = [
    "train", "TrainResult", "TrainingError",
    # re-exported: defined in envs, evaluation, logs and checkpoints
    "make_env", "check_spaces", "env_attr",
    "EvalResult", "eval_episodes", "evaluate",
    "CsvLog", "PROGRESS_FIELDS", "EPISODE_FIELDS", "plot_learning_curve",
    "CHECKPOINT", "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "read_checkpoint",
    "checkpoint_config",
]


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
    """Trains DDPG as ``config`` says, in ``run_dir``; see the module docstring.

    ``resume``: continue ``run_dir/checkpoint.pt`` up to ``train.total_steps``.
    Without it an existing checkpoint in ``run_dir`` is an error unless
    ``force``.  Raises TrainingError for problems the user can fix; on
    KeyboardInterrupt saves a checkpoint of the current state and re-raises.
    """
    from tqdm import tqdm

    d, t = config.ddpg, config.train
    run_dir = Path(run_dir)
    ckpt_path = run_dir / CHECKPOINT

    # 0. Check everything before writing anything.
    saved = starting_checkpoint(config, run_dir, resume=resume, force=force)

    # 1. Environments: one to train in, one to evaluate in (and the loop's CPU
    # under train.pin_cpus, set at the loop's start and undone at its end).
    env, eval_env, loop_cpu = training_envs(config)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    eval_set = eval_episodes(eval_env, t.eval_episodes, t.eval_seed)
    augment = symmetry_augmentation(config, eval_env)  # (in this process, same layout)

    # 2. Seeds: one seed drives every generator.
    if t.torch_threads > 0:
        torch.set_num_threads(t.torch_threads)
    random.seed(t.seed)
    np.random.seed(t.seed % 2**32)
    torch.manual_seed(t.seed)
    env.action_space.seed(t.seed)
    buffer_seed, noise_seed = np.random.SeedSequence(t.seed).spawn(2)

    # 3. Agent and replay buffer (fresh, or as they were), the logs, the clock.
    frame = env_attr(env, "canonical_frame") if d.wedge_blend else None
    agent = DDPG(obs_dim, act_dim, env.action_space.low, env.action_space.high, d,
                 noise_rng=np.random.default_rng(noise_seed), canonical_frame=frame)
    buffer = ReplayBuffer(d.buffer_size, obs_dim, act_dim, np.random.default_rng(buffer_seed))
    if saved is not None:
        state = restore(saved, agent, buffer, env)
    else:
        state = RunState()
        if force:
            clear_run_dir(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    logs = RunLogs(run_dir, f"DDPG on {config.env_id}", saved["logs"] if saved else None)
    state.start_clock()
    policies = PolicyWriter(run_dir, config, env)

    bar = tqdm(total=t.total_steps, initial=state.step, unit="step", disable=not progress,
               dynamic_ncols=True, file=sys.stderr, mininterval=0.5)
    rate = StepRate(state.step)  # for steps/s between evaluations
    next_checkpoint = (state.step // t.checkpoint_every + 1) * t.checkpoint_every
    result = None
    need_reset, obs = True, None
    ep_return, ep_length = 0.0, 0
    sent_ahead = False  # async_env: the next step's action is already with the env
    noise_state = None  # the random states from before the draws for that step
    sent_version = None  # the actor weights the env process has
    stop = _StopRequest()
    loop_affinity = os.sched_getaffinity(0) if loop_cpu is not None else None
    try:
        stop.install()
        if loop_cpu is not None:
            os.sched_setaffinity(0, {loop_cpu})
        if state.step == 0:  # the untrained actor: for a residual env, the base controller
            result = _evaluate(agent, eval_env, eval_set, stop, state, rate, logs, policies, bar)

        # 4. The loop over environment steps (in rounds over the workers with
        # train.env_workers, training/workers.py).
        if t.env_workers > 0:
            result = _train_rounds(config, env, agent, buffer, state, augment, stop, rate, bar,
                                   lambda: _evaluate(agent, eval_env, eval_set, stop, state,
                                                     rate, logs, policies, bar),
                                   logs, lambda: save_checkpoint(ckpt_path, config, agent, buffer,
                                                                 env, state, logs.rows)) or result
        while t.env_workers == 0 and state.step < t.total_steps:
            stop.check()
            tick = time.perf_counter()
            if need_reset:  # Algorithm 1: a new episode, a new noise process
                obs, _ = env.reset(seed=t.seed + state.episodes_started)
                state.episodes_started += 1
                agent.noise.reset()
                need_reset, ep_return, ep_length = False, 0.0, 0

            if t.async_env:  # the simulation runs in its process while we learn
                if not sent_ahead:
                    sent_version = _send_action(env, agent, state.step, sent_version)
                _learn(agent, buffer, state, augment, state.step + 1)  # (the buffer: one behind)
                sent_ahead = state.step + 1 < t.total_steps
                if sent_ahead:  # the env goes on to it at once, unless the episode ends
                    noise_state = _random_state(agent, env)
                    sent_version = _send_action(env, agent, state.step + 1, sent_version)
                unit_action, next_obs, reward, terminated, truncated, info = env.act_wait()
                if sent_ahead and (terminated or truncated):  # that step will not come
                    _rewind(agent, env, noise_state)
                    sent_ahead = False
            else:  # act (warm-up action or actor + noise, normalised units), step
                unit_action, noise = _plan_action(agent, env, state.step)
                if unit_action is None:
                    unit_action = agent.act_unit(obs, noise)
                next_obs, reward, terminated, truncated, info = env.step(
                    agent.scale_action(unit_action))
            state.step += 1
            buffer.add(obs, unit_action, float(reward), next_obs, terminated)
            obs = next_obs
            ep_return += float(reward)
            ep_length += 1
            if not t.async_env:
                _learn(agent, buffer, state, augment, state.step)
            rate.add(tick)
            bar.update(1)

            if state.step % t.eval_every == 0:
                result = _evaluate(agent, eval_env, eval_set, stop, state, rate, logs, policies,
                                   bar)

            if terminated or truncated:
                state.episodes_done += 1
                logs.episode({"step": state.step, "episode": state.episodes_done,
                              "return": ep_return, "length": ep_length, **scalar_info(info)})
                need_reset = True
                if state.step >= next_checkpoint:
                    save_checkpoint(ckpt_path, config, agent, buffer, env, state, logs.rows)
                    next_checkpoint = (state.step // t.checkpoint_every + 1) * t.checkpoint_every

        # 5. The end: a last evaluation, checkpoint, policy.
        if result is None or logs.last_evaluated_step() != state.step:
            result = _evaluate(agent, eval_env, eval_set, stop, state, rate, logs, policies, bar)
        else:  # evaluated at this step, but the last episode may have ended since
            logs.replot()
        save_checkpoint(ckpt_path, config, agent, buffer, env, state, logs.rows)
    except KeyboardInterrupt:
        if sent_ahead:  # the step sent ahead is abandoned (a resumed run starts anew)
            _rewind(agent, env, noise_state)
        save_checkpoint(ckpt_path, config, agent, buffer, env, state, logs.rows)
        bar.close()
        print(f"interrupted at step {state.step}: checkpoint saved to {ckpt_path} "
              "(a resumed run starts a new episode)", file=sys.stderr)
        raise
    finally:
        stop.restore()
        if loop_affinity is not None:
            os.sched_setaffinity(0, loop_affinity)
        bar.close()
        logs.close()
        env.close()
        eval_env.close()

    policy_path = policies.write("policy", agent, state,
                                 final_evaluation=dataclasses.asdict(result))
    return TrainResult(run_dir, state.step, state.episodes_done, state.wall_time(), result,
                       policy_path, losses=state.losses)


# --------------------------------------------------------------------------
# The steps of the loop


def _plan_action(agent: DDPG, env, at_step: int) -> tuple[np.ndarray | None, np.ndarray]:
    """``noise.plan_action`` with the agent's noise and the env's action space."""
    return plan_action(agent, at_step, agent.noise,
                       lambda: agent.unscale_action(env.action_space.sample()))


def _learn(agent: DDPG, buffer: ReplayBuffer, state: RunState, augment, at_step: int) -> None:
    """The updates of step ``at_step`` (after learning_starts): fractional
    updates per step accumulate as credit."""
    d = agent.config
    if at_step > d.learning_starts and buffer.size > 0:  # (async_env: one behind)
        state.update_credit += d.gradient_steps_per_env_step
        while state.update_credit >= 1.0 - 1e-9:  # 10 x 0.1 is 0.999...: still one
            state.losses = agent.update(buffer.sample(d.batch_size, augment))
            state.update_credit -= 1.0


def _send_action(env, agent: DDPG, at_step: int, sent_version):
    """async_env: what step ``at_step`` does, to the env process (with the
    actor's weights when they changed since ``sent_version``); returns the
    version the env process has now."""
    unit, noise = _plan_action(agent, env, at_step)
    actor = None
    if unit is None and sent_version != agent.actor_version:
        actor, sent_version = numpy_actor(agent.actor), agent.actor_version
    env.act_async(actor, unit, noise)
    return sent_version


def _random_state(agent: DDPG, env):
    """The random states a step's draws change, for ``_rewind``."""
    return agent.noise.state_dict(), env.action_space.np_random.bit_generator.state


def _rewind(agent: DDPG, env, point) -> None:
    """Takes back the random draws made for a step that did not come."""
    agent.noise.load_state_dict(point[0])
    env.action_space.np_random.bit_generator.state = point[1]


def _evaluate(agent: DDPG, eval_env, eval_set, stop, state: RunState, rate: StepRate,
              logs: RunLogs, policies: PolicyWriter, bar) -> EvalResult:
    """An evaluation of the actor (no noise) on the fixed set: a progress row,
    the learning curve redrawn, best_policy.pt when it is the best so far."""
    result = evaluate(lambda o: agent.act(o, noise=False), eval_env, eval_set,
                      check=stop.check)
    logs.evaluation({
        "step": state.step, "episodes": state.episodes_done,
        "wall_time": round(state.wall_time(), 3), "steps_per_s": rate.per_s(state.step),
        "eval_mean_return": result.mean_return, "eval_std_return": result.std_return,
        "eval_recovered_fraction": result.recovered_fraction,
        "eval_nonfinite_episodes": result.nonfinite_episodes,
        **state.losses, "n_updates": agent.n_updates})
    if policies.config.train.keep_evaluated_actors:
        policies.write(f"{ACTORS_DIR}/step_{state.step:06d}", agent, state,
                       evaluation=dataclasses.asdict(result),
                       selected_as=f"the actor evaluated at step {state.step}")
    if state.best_score is None or result.score() > state.best_score:
        state.best_score = result.score()
        policies.write("best_policy", agent, state, evaluation=dataclasses.asdict(result),
                       selected_as="best evaluation so far (recovered fraction, then mean "
                                   "return) on the fixed evaluation set")
    postfix = {"eval": f"{result.mean_return:.1f}"}
    if result.recovered_fraction is not None:
        postfix["recovered"] = f"{result.recovered_fraction:.0%}"
    bar.set_postfix(postfix, refresh=False)
    rate.restart(state.step)
    return result


# With env workers: the steps each worker has queued beyond the one it takes,
# slack so that a worker held up for a moment (a contact-heavy step, the
# learner on its CPU) does not hold up the round.  Two workers here, steps/s:
# 1 -> 2 gave 10-30 % more, 2 -> 8 another 5-10 %.  A queued step's action
# comes from the actor of the round it was sent in, at most 9 rounds old.
SEND_AHEAD = 8


def _train_rounds(config: TrainingConfig, pool, agent: DDPG, buffer: ReplayBuffer,
                  state: RunState, augment, stop, rate: StepRate, bar, evaluate_now, logs,
                  checkpoint) -> EvalResult | None:
    """Step 4 on ``pool``'s workers (training/workers.py): in each round every
    worker has a step in flight and SEND_AHEAD more queued; the updates for
    the round's steps run meanwhile; then one transition from each worker
    goes into the buffer, in worker order.  Evaluations and checkpoints come
    between rounds.  Returns the last evaluation (None if there was none)."""
    from ballbot_drake.training.workers import Lane

    t = config.train
    lanes = [Lane(worker) for worker in pool.workers]
    turns = pool.loop_turns  # the CPUs the loop takes in turn (empty: not pinned)
    affinity = os.sched_getaffinity(0) if turns else None
    try:
        return _rounds(t, lanes, agent, buffer, state, augment, stop, rate, bar, evaluate_now,
                       logs, checkpoint, turns)
    finally:
        if affinity is not None:
            os.sched_setaffinity(0, affinity)


def _rounds(t, lanes, agent, buffer, state, augment, stop, rate, bar, evaluate_now, logs,
            checkpoint, turns) -> EvalResult | None:
    """The rounds of ``_train_rounds``, with the loop on CPU ``turns[r % len]`` in round r."""
    result = None
    next_checkpoint = (state.step // t.checkpoint_every + 1) * t.checkpoint_every
    cache = {}  # the NumPy actor of the current weights, built once a round

    def send(lane, outstanding: int) -> None:
        unit, noise = lane.plan(agent, state.step + outstanding)
        actor = None
        if unit is None and lane.version != agent.actor_version:
            if cache.get("version") != agent.actor_version:
                cache.update(version=agent.actor_version, actor=numpy_actor(agent.actor))
            actor, lane.version = cache["actor"], agent.actor_version
        lane.worker.act_async(actor, unit, noise)
        lane.in_flight += 1

    rounds = 0
    while state.step < t.total_steps:
        stop.check()
        tick = time.perf_counter()
        if turns:
            os.sched_setaffinity(0, {turns[rounds % len(turns)]})
        rounds += 1
        outstanding = sum(lane.in_flight for lane in lanes)
        for lane in lanes:  # a new episode where one ended; a step for every idle worker
            if lane.in_flight == 0 and state.step + outstanding < t.total_steps:
                if lane.need_reset:
                    lane.start(t.seed, state.episodes_started, agent)
                    state.episodes_started += 1
                send(lane, outstanding)
                outstanding += 1
        busy = [lane for lane in lanes if lane.in_flight > 0]
        for k in range(len(busy)):  # the round's updates, while the workers simulate
            _learn(agent, buffer, state, augment, state.step + k + 1)
        for lane in busy:  # the next steps sent ahead, so each worker goes straight on
            while lane.in_flight <= SEND_AHEAD and state.step + outstanding < t.total_steps:
                send(lane, outstanding)
                outstanding += 1
        evaluated_before = state.step // t.eval_every
        for lane in busy:  # the transitions, in worker order
            unit, next_obs, reward, terminated, truncated, info = lane.worker.act_wait()
            lane.in_flight -= 1
            state.step += 1
            buffer.add(lane.obs, unit, float(reward), next_obs, terminated)
            lane.obs = next_obs
            lane.ep_return += float(reward)
            lane.ep_length += 1
            if terminated or truncated:  # an act sent ahead of this end is dropped
                outstanding -= lane.in_flight
                lane.in_flight, lane.need_reset = 0, True
                state.episodes_done += 1
                logs.episode({"step": state.step, "episode": state.episodes_done,
                              "return": lane.ep_return, "length": lane.ep_length,
                              **scalar_info(info)})
        rate.add(tick)
        bar.update(len(busy))
        if state.step // t.eval_every > evaluated_before:
            result = evaluate_now()
        if state.step >= next_checkpoint:  # between rounds: the workers mid-episode
            checkpoint()
            next_checkpoint = (state.step // t.checkpoint_every + 1) * t.checkpoint_every
    return result


# --------------------------------------------------------------------------
# Ctrl-C


class _StopRequest:
    """Ctrl-C (SIGINT) while training: the first sets a flag that the loop
    checks between steps; a second goes to the handler that was there before
    (Python's default raises KeyboardInterrupt) and, if that one returns,
    raises KeyboardInterrupt: a stop at once.

    Installed in the main thread over whatever Python handler is there (the
    default, a program's own, SIG_DFL), which ``restore`` puts back.  Not
    where SIGINT is ignored (SIG_IGN: the process asked not to be stopped by
    it, as a shell's background job is) or its handler was set outside Python
    (it could not be put back)."""

    def __init__(self):
        self.requested = False
        self._previous = None  # the handler to put back; None: not installed

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        previous = signal.getsignal(signal.SIGINT)
        if previous is None or previous is signal.SIG_IGN:
            return
        signal.signal(signal.SIGINT, self._handle)
        self._previous = previous

    def _handle(self, signum, frame):
        if not self.requested:
            self.requested = True
            return
        if callable(self._previous):  # not SIG_DFL
            self._previous(signum, frame)
        raise KeyboardInterrupt

    def check(self) -> None:
        if self.requested:
            raise KeyboardInterrupt

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
