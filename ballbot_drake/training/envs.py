"""The environments of a training run: ``make_env`` (gymnasium.make with clear
errors for what DDPG cannot use, optionally in a child process) and the
training and evaluation pair ``train`` builds from a TrainingConfig.  What
the Ballbot envs need besides (registration, env_config, domain
randomisation) is training/ballbot.py's."""

import gymnasium as gym
import numpy as np

from ballbot_drake.params import ConfigError, load_config
from ballbot_drake.training.ballbot import (
    env_kwargs,
    import_envs,
    task_kwargs,
    training_env_factory,
)
from ballbot_drake.training.config import TrainingConfig
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.remote_env import SubprocessEnv, allowed_cpus
from ballbot_drake.training.workers import EnvPool
from ballbot_drake.typed_yaml import short_error


def make_env(env_id: str, env_config: str = "", remote: bool = False,
             cpu: int | None = None, allocator: str = "system",
             extra_kwargs: dict | None = None) -> gym.Env:
    """gymnasium.make(env_id), with a clear TrainingError for what DDPG cannot use.

    ``env_config``: a project parameter file for the Ballbot envs ("" = defaults).
    ``remote``: build it in a child process (``SubprocessEnv``, for
    ``train.async_env``), kept on CPU ``cpu`` if given, with malloc
    ``allocator`` (``train.env_allocator``).  ``extra_kwargs``: more of
    ``gym.make``'s keyword arguments (the task's, ``ballbot.task_kwargs``).
    """
    kwargs = {**env_kwargs(env_id, env_config), **(extra_kwargs or {})}
    import_envs(env_id)
    try:
        if remote:
            gym.spec(env_id)  # an unknown id fails here, before a process starts
            if env_config:
                load_config(env_config)
            env = SubprocessEnv(env_id, cpu=cpu, allocator=allocator, **kwargs)
        else:
            env = gym.make(env_id, **kwargs)
    except ConfigError as err:
        raise TrainingError(f"env_config: {short_error(err)}") from None
    except gym.error.Error as err:
        raise TrainingError(f"unknown environment id '{env_id}' ({short_error(err)})") from None
    try:
        check_spaces(env, env_id)
    except TrainingError:
        env.close()
        raise
    return env


def check_spaces(env: gym.Env, env_id: str = "") -> None:
    name = f"environment '{env_id}'" if env_id else "the environment"
    act, obs = env.action_space, env.observation_space
    if not isinstance(act, gym.spaces.Box):
        raise TrainingError(f"{name} has a {type(act).__name__} action space; DDPG needs a Box")
    if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
        raise TrainingError(f"{name} has an unbounded action space; DDPG needs finite bounds")
    if len(act.shape) != 1:
        raise TrainingError(f"{name} has actions of shape {act.shape}; DDPG needs a vector")
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
        raise TrainingError(f"{name} needs a 1-D Box observation space, got {obs}")


def env_attr(env: gym.Env, name: str):
    """An attribute of the env or of one of its wrappers, or None."""
    try:
        return env.get_wrapper_attr(name)
    except AttributeError:
        return None


def training_envs(config: TrainingConfig) -> tuple[gym.Env, gym.Env, int | None]:
    """The environment to train in (in its own process with ``train.async_env``),
    a separate one to evaluate in, and the CPU for the loop itself; with
    ``train.env_workers`` N >= 1, an ``EnvPool`` of N (training/workers.py).

    ``train.pin_cpus`` (with async_env, two or more CPUs allowed): the env's
    process on the last allowed CPU, the loop on the first (None: not pinned).
    """
    t = config.train
    if t.env_workers > 0:  # N workers, each in its process or Ray actor
        try:
            pool = EnvPool(config)
        except RuntimeError as err:  # a worker could not build its env
            raise TrainingError(f"env workers: {short_error(err)}") from None
        check_spaces(pool, config.env_id)
        return pool, make_env(config.env_id, config.env_config,
                              extra_kwargs=task_kwargs(config)), pool.loop_cpu
    cpus = sorted(allowed_cpus()) if t.async_env and t.pin_cpus else []
    env_cpu, loop_cpu = (cpus[-1], cpus[0]) if len(cpus) >= 2 else (None, None)
    if config.domain_randomization.variants > 0:
        # Training on randomised robots (training/ballbot.py); the
        # evaluation stays on the nominal one.
        factory, kwargs = training_env_factory(config)
        if t.async_env:
            env = SubprocessEnv(factory, cpu=env_cpu, allocator=t.env_allocator, **kwargs)
        else:
            env = factory(**kwargs)
        check_spaces(env, config.env_id)
    else:
        env = make_env(config.env_id, config.env_config, remote=t.async_env, cpu=env_cpu,
                       allocator=t.env_allocator, extra_kwargs=task_kwargs(config))
    eval_env = make_env(config.env_id, config.env_config, extra_kwargs=task_kwargs(config))
    return env, eval_env, loop_cpu

