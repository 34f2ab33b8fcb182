"""What training does for the Ballbot environments alone, in one place.

The loop, the algorithms, the env workers and the evaluation are generic over
gymnasium Box environments.  The Ballbot envs (``ballbot_drake.gym_env``, ids
``Ballbot*``, ``is_ballbot``) add:

- registration: their ids exist once ``ballbot_drake.gym_env`` is imported
  (``import_envs``);
- ``env_config``: a project parameter file, passed as
  ``gym.make(env_id, config=...)`` (``env_kwargs``, ``training_env_factory``);
- the task (the config's ``task`` section): what an episode scores, the
  paper's reward or the recovery map's verdict, passed as the env's keyword
  arguments (``task_kwargs``; none for the paper's, the env's default);
- domain randomisation (the config's ``domain_randomization`` section,
  ``DomainRandomization``): ``draw_truths`` draws ``variants`` simulated
  robots from its ranges (seeded); ``RandomizedEnv`` holds one
  BallbotRecovery env per robot (each with its own diagram: a mass or a
  friction is part of the plant) and runs each episode on one of them,
  picked with the episode's seed.  The controllers, the observation and the
  action are the nominal model's in every variant, so the policy sees one
  task whose robot varies;
- the canonical wedge (``symmetry``): a policy file records the wedge
  its actor acts in (``policy_wedge_deg``), and with ``ddpg.wedge_blend`` the
  algorithm acts and learns through the blend across the wedge's edges that
  the compound controller applies in the diagram (``wedge_frame``; the
  blended actor, torch, is ``wedge_actor``'s);
- symmetry augmentation (``ddpg.symmetry_augmentation``): minibatches moved
  by the env's ``augment_batch`` (``symmetry_augmentation``).
"""

import copy
import functools
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from ballbot_drake.params import Config, load_config, validate
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.typed_yaml import short_error


def is_ballbot(env_id) -> bool:
    """Whether ``env_id`` names one of the Ballbot envs (a string starting "Ballbot")."""
    return isinstance(env_id, str) and env_id.startswith("Ballbot")


def import_envs(env_id: str) -> None:
    """For a Ballbot id: registers the Ballbot envs (imports ``ballbot_drake.gym_env``),
    with a TrainingError if that fails."""
    if not is_ballbot(env_id):
        return
    try:
        import ballbot_drake.gym_env  # noqa: F401  (heavy: Drake; only for these ids)
    except Exception as err:
        raise TrainingError(
            f"environment '{env_id}' needs ballbot_drake.gym_env, which failed to "
            f"import ({type(err).__name__}: {short_error(err)})") from None


def env_kwargs(env_id: str, env_config: str) -> dict:
    """``gym.make``'s keyword arguments for ``env_config`` ("" = the defaults)."""
    if not env_config:
        return {}
    if not is_ballbot(env_id):
        raise TrainingError(f"env_config is for the Ballbot environments, not '{env_id}'")
    return {"config": env_config}


def task_kwargs(config) -> dict:
    """The env's keyword arguments for ``config.task`` (a TrainingConfig's):
    none for the paper's task (the env's default), else the task's name and
    numbers (``gym_env.BallbotRecoveryEnv``)."""
    task = config.task
    if task.name == "paper":
        return {}
    return {"task": task.name, "success_reward": task.success_reward,
            "fall_cost": task.fall_cost, "tilt_cost": task.tilt_cost}


def training_env_factory(config):
    """(env id or factory, keyword arguments) for the training env of ``config``
    (a TrainingConfig): the gymnasium id, or ``RandomizedEnv`` under domain
    randomisation; with the task's keyword arguments (``task_kwargs``)."""
    if config.domain_randomization.variants > 0:
        return functools.partial(RandomizedEnv, config.domain_randomization), {
            "config": config.env_config or None, **task_kwargs(config)}
    kwargs = {"config": config.env_config} if config.env_config else {}
    return config.env_id, {**kwargs, **task_kwargs(config)}


def _env_attr(env, name: str):
    """An attribute of the env or of one of its wrappers, or None."""
    try:
        return env.get_wrapper_attr(name)
    except AttributeError:
        return None


# --------------------------------------------------------------------------
# Domain randomisation


@dataclass
class DomainRandomization:
    """Train on robots that differ from the model (``config.truth``): before
    training, ``variants`` robots are drawn, each factor and noise uniform in
    its [low, high] (from ``seed``); each episode runs on one of them, picked
    with the episode's seed.  ``variants`` 0 is off: the paper's setting."""

    variants: int = 0
    seed: int = 0
    body_mass: list[float] = field(default_factory=lambda: [1.0, 1.0])  # factors
    com_height: list[float] = field(default_factory=lambda: [1.0, 1.0])
    body_inertia: list[float] = field(default_factory=lambda: [1.0, 1.0])
    floor_friction: list[float] = field(default_factory=lambda: [1.0, 1.0])
    roller_friction: list[float] = field(default_factory=lambda: [1.0, 1.0])
    current_limit: list[float] = field(default_factory=lambda: [1.0, 1.0])
    tilt_noise_deg: list[float] = field(default_factory=lambda: [0.0, 0.0])  # sigma
    delay_steps: list[int] = field(default_factory=lambda: [0, 0])  # plant steps


DR_FACTORS = ("body_mass", "com_height", "body_inertia", "floor_friction", "roller_friction",
              "current_limit")


def draw_truths(dr: DomainRandomization) -> list[dict]:
    """``dr.variants`` dicts of config.truth fields, uniform in their ranges."""
    rng = np.random.default_rng(dr.seed)
    out = []
    for _ in range(dr.variants):
        draw = {name: float(rng.uniform(*getattr(dr, name))) for name in DR_FACTORS}
        draw["tilt_noise_deg"] = float(rng.uniform(*dr.tilt_noise_deg))
        lo, hi = dr.delay_steps
        draw["delay_steps"] = int(rng.integers(int(lo), int(hi) + 1))
        draw["noise_seed"] = int(rng.integers(0, 2**31 - 1))
        out.append(draw)
    return out


def variant_config(base: Config, draw: dict) -> Config:
    config = copy.deepcopy(base)
    for name, value in draw.items():
        setattr(config.truth, name, value)
    return validate(config)


class RandomizedEnv(gym.Env):
    """Episodes on randomised robots (see the module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, dr: DomainRandomization, config: Config | str | None = None,
                 **task):
        """``task``: the env's task keyword arguments (``task_kwargs``)."""
        from ballbot_drake.gym_env import BallbotRecoveryEnv  # (heavy: Drake)

        base = config if isinstance(config, Config) else load_config(config)
        self.draws = draw_truths(dr)
        self.envs = [BallbotRecoveryEnv(variant_config(base, d), **task) for d in self.draws]
        first = self.envs[0]
        self.action_space = first.action_space
        self.observation_space = first.observation_space
        self.eval_reset_options = first.eval_reset_options
        self.augment_batch = first.augment_batch
        self.canonical_frame = first.canonical_frame
        self.current = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.current = int(self.np_random.integers(len(self.envs)))
        return self.envs[self.current].reset(seed=seed, options=options)

    def step(self, action):
        return self.envs[self.current].step(action)

    def close(self):
        for env in self.envs:
            env.close()


# --------------------------------------------------------------------------
# The canonical wedge


def policy_wedge_deg(config) -> float | None:
    """The canonical wedge a policy trained as ``config`` (a TrainingConfig)
    acts in, as its file records it: the env config's
    ``controller.residual_wedge_deg`` for the Ballbot envs, else None."""
    if not is_ballbot(config.env_id):
        return None
    return load_config(config.env_config or None).controller.residual_wedge_deg


def policy_residual_base(config) -> str:
    """The controller a policy trained as ``config`` learned on top of, as
    its file records it: the env config's ``controller.residual_base`` for
    the Ballbot envs, else "lqr"."""
    if not is_ballbot(config.env_id):
        return "lqr"
    return load_config(config.env_config or None).controller.residual_base


def wedge_frame(env, wedge_blend: bool):
    """The env's canonical frame (``symmetry.CanonicalFrame``) for an
    algorithm with ``wedge_blend`` on; None otherwise or where it has none."""
    return _env_attr(env, "canonical_frame") if wedge_blend else None


# --------------------------------------------------------------------------
# Symmetry augmentation


def symmetry_augmentation(enabled: bool, env, env_id: str, section: str = "ddpg"):
    """The env's ``augment_batch`` for ``SECTION.symmetry_augmentation``
    ``enabled`` (None when off); ``section``: the config section that holds
    the option, for the error."""
    if not enabled:
        return None
    augment = _env_attr(env, "augment_batch")
    if augment is None:
        raise TrainingError(f"{section}.symmetry_augmentation: environment '{env_id}' "
                            "offers no augment_batch")
    return augment
