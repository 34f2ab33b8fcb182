"""Deterministic evaluation of an actor on a fixed set of episodes.

Eval episode i is reset with ``eval_seed + i`` and, where the environment
has an attribute ``eval_reset_options`` (a list of dicts), with
``options=eval_reset_options[i]``; then exactly that many episodes are run.
When the final ``info`` of an episode has a boolean "recovered", the
recovered fraction is reported.
"""

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from ballbot_drake.training.envs import env_attr


@dataclass
class EvalResult:
    mean_return: float
    std_return: float
    recovered_fraction: float | None  # None when the env reports no "recovered"
    returns: list[float]
    lengths: list[int]
    nonfinite_episodes: int  # episodes ended by a NaN/inf action (count as failed)

    def summary(self) -> str:
        text = f"return {self.mean_return:.1f} +- {self.std_return:.1f}"
        if self.recovered_fraction is not None:
            text += f", recovered {self.recovered_fraction:.0%}"
        if self.nonfinite_episodes:
            text += f", {self.nonfinite_episodes} non-finite-action episode(s)"
        return text

    def score(self) -> tuple[float, float]:
        """What makes one evaluation better than another (best_policy.pt):
        the recovered fraction first (-inf for envs without "recovered"),
        then the mean return."""
        return (-math.inf if self.recovered_fraction is None else self.recovered_fraction,
                self.mean_return)


def eval_episodes(env: gym.Env, n_episodes: int, eval_seed: int) -> list[tuple[int, dict]]:
    """The fixed evaluation set: (reset seed, reset options) for each episode."""
    options = env_attr(env, "eval_reset_options")
    if options is not None:
        return [(eval_seed + i, dict(o)) for i, o in enumerate(options)]
    return [(eval_seed + i, None) for i in range(n_episodes)]


def evaluate(act, env: gym.Env, episodes: list[tuple[int, dict]], check=None,
             outcomes: list | None = None) -> EvalResult:
    """Runs ``act(obs) -> action`` (deterministic) on each (seed, options).

    An action with a NaN or inf ends its episode, which counts as failed.
    ``check``, if given, is called before each step (it may raise to stop).
    ``outcomes``, if given, gets (options, recovered) appended per episode
    (the curriculum's edges come from them).
    """
    returns, lengths, recovered = [], [], []
    nonfinite, reports_recovered = 0, False
    for seed, options in episodes:
        obs, info = env.reset(seed=seed, options=options)
        total, length, final_info = 0.0, 0, {}
        while True:
            if check is not None:
                check()
            action = act(obs)
            if not np.all(np.isfinite(action)):
                nonfinite += 1
                final_info = {"recovered": False}
                break
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            length += 1
            if terminated or truncated:
                final_info = info
                reports_recovered |= isinstance(info.get("recovered"), (bool, np.bool_))
                break
        returns.append(total)
        lengths.append(length)
        recovered.append(bool(final_info.get("recovered", False)))
        if outcomes is not None:
            outcomes.append((options, recovered[-1]))
    return EvalResult(
        mean_return=float(np.mean(returns)),
        std_return=float(np.std(returns)),
        recovered_fraction=float(np.mean(recovered)) if reports_recovered else None,
        returns=returns, lengths=lengths, nonfinite_episodes=nonfinite,
    )
