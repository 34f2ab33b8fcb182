"""What the step loops of a training run share: ``Run``.

``train`` (loop.py) builds one ``Run`` and hands it to the step loop of the
run's mode: ``sync_loop`` (the loop steps its own env), ``pipelined_loop``
(``train.async_env``: the env steps in its own process meanwhile) or
``worker_loop`` (``train.env_workers``: rounds over N workers).  Each loop
acts and collects transitions its own way; what they do alike is here:

- ``plan_action``: a step's warm-up action, or the noise for the actor's;
- ``store``: a transition into the replay buffer, counted in the episode's
  return and length and in the run's steps;
- ``learn``: the updates owed for a step, after ``learning_starts``
  (``gradient_steps_per_env_step``, fractional ones accumulating as credit);
- ``evaluate``: the actor without noise on the fixed evaluation set, a row
  of progress.csv, best_policy.pt when it is the best so far (and
  actors/step_NNNNNN.pt with ``train.keep_evaluated_actors``);
- ``new_episode`` / ``end_episode``: episode k is reset with ``seed + k``
  (and the noise process reset), from the curriculum's start for it when
  there is one (``reset_options``, training/curriculum.py); a row of
  episodes.csv;
- ``checkpoint`` / ``maybe_checkpoint``: checkpoint.pt, at the first episode
  end (the worker loop: round end) after each ``train.checkpoint_every``;
- ``stop``: Ctrl-C (``StopRequest``), checked before each step.

The algorithm is reached through ``OffPolicyAlgorithm``'s names alone.
"""

import dataclasses
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ballbot_drake.training.checkpoints import ACTORS_DIR, RunState, save_checkpoint
from ballbot_drake.training.config import TrainingConfig
from ballbot_drake.training.curriculum import mean_edge
from ballbot_drake.training.evaluation import EvalResult, evaluate
from ballbot_drake.training.logs import RunLogs, StepRate, scalar_info
from ballbot_drake.training.noise import plan_action
from ballbot_drake.training.off_policy import OffPolicyAlgorithm
from ballbot_drake.training.policy_io import PolicyWriter
from ballbot_drake.training.replay import ReplayBuffer


@dataclass
class Episode:
    """An episode in progress: its latest observation, its return and length
    so far (an env worker's ``workers.Lane`` has the same three)."""

    obs: np.ndarray | None = None
    ep_return: float = 0.0
    ep_length: int = 0


class Run:
    """One training run's algorithm, buffer, envs, counters and files (see the
    module's docstring)."""

    def __init__(self, config: TrainingConfig, algorithm: OffPolicyAlgorithm,
                 buffer: ReplayBuffer, env, eval_env, eval_set: list, augment,
                 state: RunState, logs: RunLogs, policies: PolicyWriter, checkpoint_path: Path,
                 progress: bool, curriculum=None):
        self.config, self.algorithm, self.buffer = config, algorithm, buffer
        self.curriculum = curriculum  # a curriculum.Curriculum, or None
        self.hp = algorithm.config  # its hyper-parameters (batch_size, learning_starts, ...)
        self.env, self.eval_env, self.eval_set, self.augment = env, eval_env, eval_set, augment
        self.state, self.logs, self.policies = state, logs, policies
        self.checkpoint_path = checkpoint_path
        t = config.train
        self.stop = StopRequest()
        self.bar = tqdm(total=t.total_steps, initial=state.step, unit="step",
                        disable=not progress, dynamic_ncols=True, file=sys.stderr,
                        mininterval=0.5)
        self.rate = StepRate(state.step)  # for steps/s between evaluations
        self.next_checkpoint = (state.step // t.checkpoint_every + 1) * t.checkpoint_every

    # ---- acting and storing ----------------------------------------------

    def new_episode(self) -> Episode:
        """Resets the env for the run's next episode (Algorithm 1: a new
        episode, a new noise process)."""
        state = self.state
        obs, _ = self.env.reset(seed=self.config.train.seed + state.episodes_started,
                                options=self.reset_options(state.episodes_started))
        state.episodes_started += 1
        self.algorithm.noise.reset()
        return Episode(obs)

    def reset_options(self, episode: int) -> dict | None:
        """Episode ``episode``'s reset options: the curriculum's start, or None
        (the env's own draw)."""
        return None if self.curriculum is None else self.curriculum.reset_options(episode)

    def plan_action(self, at_step: int) -> tuple[np.ndarray | None, np.ndarray]:
        """``noise.plan_action`` with the algorithm's noise and the env's action space."""
        algorithm = self.algorithm
        return plan_action(algorithm, at_step, algorithm.noise,
                           lambda: algorithm.unscale_action(self.env.action_space.sample()))

    def store(self, episode, unit_action, reward, next_obs, terminated) -> None:
        """The transition from ``episode.obs`` (an ``Episode`` or a ``Lane``)."""
        self.state.step += 1
        self.buffer.add(episode.obs, unit_action, float(reward), next_obs, terminated)
        episode.obs = next_obs
        episode.ep_return += float(reward)
        episode.ep_length += 1

    def step_done(self, since: float, steps: int = 1) -> None:
        """``steps`` steps taken since ``since`` (a time.perf_counter())."""
        self.rate.add(since)
        self.bar.update(steps)

    def end_episode(self, episode, info: dict) -> None:
        self.state.episodes_done += 1
        self.logs.episode({"step": self.state.step, "episode": self.state.episodes_done,
                           "return": episode.ep_return, "length": episode.ep_length,
                           **scalar_info(info)})

    # ---- learning --------------------------------------------------------

    def learn(self, at_step: int) -> None:
        """The updates of step ``at_step`` (after learning_starts): fractional
        updates per step accumulate as credit."""
        hp, state, buffer = self.hp, self.state, self.buffer
        if at_step > hp.learning_starts and buffer.size > 0:  # (async_env: one behind)
            state.update_credit += hp.gradient_steps_per_env_step
            while state.update_credit >= 1.0 - 1e-9:  # 10 x 0.1 is 0.999...: still one
                state.losses = self.algorithm.update(buffer.sample(hp.batch_size, self.augment))
                state.update_credit -= 1.0

    # ---- evaluations and checkpoints -------------------------------------

    def evaluate(self, scheduled: bool = True) -> EvalResult:
        """An evaluation of the actor (no noise) on the fixed set: a progress row,
        the learning curve redrawn, best_policy.pt when it is the best so far.
        ``scheduled`` (the evaluations at step 0 and every eval_every steps,
        not the extra one at a run's end, which a resumed run would not
        have had): the curriculum's edges move to its verdicts."""
        algorithm, state, policies = self.algorithm, self.state, self.policies
        outcomes = [] if self.curriculum is not None else None
        result = evaluate(lambda o: algorithm.act(o, noise=False), self.eval_env,
                          self.eval_set, check=self.stop.check, outcomes=outcomes)
        extra = {}
        if self.curriculum is not None:
            if scheduled:
                self.curriculum.update(outcomes)
            extra["curriculum_mean_edge_deg"] = mean_edge(self.curriculum)
        self.logs.evaluation({
            "step": state.step, "episodes": state.episodes_done,
            "wall_time": round(state.wall_time(), 3), "steps_per_s": self.rate.per_s(state.step),
            "eval_mean_return": result.mean_return, "eval_std_return": result.std_return,
            "eval_recovered_fraction": result.recovered_fraction,
            "eval_nonfinite_episodes": result.nonfinite_episodes,
            **state.losses, "n_updates": algorithm.n_updates, **extra})
        if self.config.train.keep_evaluated_actors:
            policies.write(f"{ACTORS_DIR}/step_{state.step:06d}", algorithm, state,
                           evaluation=dataclasses.asdict(result),
                           selected_as=f"the actor evaluated at step {state.step}")
        if state.best_score is None or result.score() > state.best_score:
            state.best_score = result.score()
            policies.write("best_policy", algorithm, state,
                           evaluation=dataclasses.asdict(result),
                           selected_as="best evaluation so far (recovered fraction, then mean "
                                       "return) on the fixed evaluation set")
        postfix = {"eval": f"{result.mean_return:.1f}"}
        if result.recovered_fraction is not None:
            postfix["recovered"] = f"{result.recovered_fraction:.0%}"
        self.bar.set_postfix(postfix, refresh=False)
        self.rate.restart(state.step)
        return result

    def checkpoint(self) -> None:
        extra = None
        if self.curriculum is not None:
            extra = {"curriculum": self.curriculum.state_dict()}
        save_checkpoint(self.checkpoint_path, self.config, self.algorithm, self.buffer,
                        self.env, self.state, self.logs.rows, extra)

    def maybe_checkpoint(self) -> None:
        """A checkpoint if the run has passed the next multiple of checkpoint_every."""
        if self.state.step >= self.next_checkpoint:
            self.checkpoint()
            every = self.config.train.checkpoint_every
            self.next_checkpoint = (self.state.step // every + 1) * every


# --------------------------------------------------------------------------
# Ctrl-C


class StopRequest:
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
