"""Shared fixtures: the default configuration and cached episode runners.

Building a closed-loop diagram and settling the robot takes about a second,
so tests share one runner per (controller, time step).
"""

import logging

import pytest

from ballbot_drake.params import Config, load_config

logging.getLogger("drake").setLevel(logging.WARNING)

_RUNNERS = {}


@pytest.fixture(scope="session")
def config() -> Config:
    return load_config()


def runner_for(controller: str, time_step: float | None = None, policy=None):
    """A cached EpisodeRunner for the default config (optionally another step)."""
    from ballbot_drake.recovery import EpisodeRunner

    key = (controller, time_step, policy)  # the key keeps the policy alive
    if key not in _RUNNERS:
        cfg = load_config()
        if time_step is not None:
            cfg.contact.time_step = time_step
        _RUNNERS[key] = EpisodeRunner(cfg, controller, policy)
    return _RUNNERS[key]


@pytest.fixture(scope="session")
def runner():
    """runner(controller, time_step=None): a shared EpisodeRunner."""
    return runner_for


def make_random_policy(path, env, scale=0.3, seed=0, obs_dim=7):
    """An untrained actor saved as a policy file; its output layer is scaled
    up from the tiny initialisation so that it acts."""
    import torch

    from ballbot_drake.networks import Actor
    from ballbot_drake.policy_file import save_policy

    torch.manual_seed(seed)
    actor = Actor(obs_dim, 2, (64, 64), True, 5.0)
    with torch.no_grad():
        actor.out.weight.mul_(scale / 3e-3)
    save_policy(path, actor, env, {"note": "random, for tests"})
    return path


@pytest.fixture(scope="session")
def random_policy():
    """random_policy(path, env, scale=..., seed=..., obs_dim=...) -> path."""
    return make_random_policy
