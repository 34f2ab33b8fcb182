"""Exploration noise added to the actor's normalised [-1, 1] action.

Each process owns a ``numpy.random.Generator``; ``state_dict()`` holds that
generator's state and the process's own state (the OU value), so a restored
process continues with exactly the same samples.  ``reset()`` is called at
each episode start (Algorithm 1: "Initialize a random process N").

A noise schedule (``ddpg.noise_schedule``: [step, sigma] pairs) makes sigma
piecewise constant in the run's env steps (``scheduled_sigma``);
``plan_action`` sets it before each step's draw, so it is a function of the
step alone: a resumed run (whose checkpoint has the step and the config)
goes on with the same sigma.
"""

import math

import numpy as np


class ActionNoise:
    """Base: zero noise (noise_type "none")."""

    def __init__(self, act_dim: int, rng: np.random.Generator):
        self.act_dim = int(act_dim)
        self.rng = rng

    def __call__(self) -> np.ndarray:
        return np.zeros(self.act_dim)

    def reset(self) -> None:
        pass

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]


class GaussianNoise(ActionNoise):
    """Independent N(0, sigma^2) samples."""

    def __init__(self, act_dim: int, sigma: float, rng: np.random.Generator):
        super().__init__(act_dim, rng)
        self.sigma = float(sigma)

    def __call__(self) -> np.ndarray:
        return self.rng.normal(0.0, self.sigma, self.act_dim)


class OrnsteinUhlenbeckNoise(ActionNoise):
    """x <- x + theta (0 - x) dt + sigma sqrt(dt) N(0, 1), reset to 0.

    Stable-baselines' OrnsteinUhlenbeckActionNoise (mean 0, x0 = 0).  Its
    stationary standard deviation is sigma / sqrt(2 theta - theta^2 dt), about
    1.8 sigma for theta 0.15 and dt 0.01, approached over about 1 / (theta dt)
    (670) steps: a slowly drifting offset rather than jitter.
    """

    def __init__(
        self, act_dim: int, sigma: float, theta: float, dt: float, rng: np.random.Generator
    ):
        super().__init__(act_dim, rng)
        self.sigma, self.theta, self.dt = float(sigma), float(theta), float(dt)
        self.x = np.zeros(self.act_dim)

    def __call__(self) -> np.ndarray:
        self.x = (
            self.x
            - self.theta * self.x * self.dt
            + self.sigma * math.sqrt(self.dt) * self.rng.normal(size=self.act_dim)
        )
        return self.x.copy()

    def reset(self) -> None:
        self.x = np.zeros(self.act_dim)

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "x": self.x.tolist()}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.x = np.asarray(state["x"], dtype=np.float64)


def make_noise(
    noise_type: str, act_dim: int, sigma: float, theta: float, dt: float,
    rng: np.random.Generator,
) -> ActionNoise:
    if noise_type == "gaussian":
        return GaussianNoise(act_dim, sigma, rng)
    if noise_type == "ou":
        return OrnsteinUhlenbeckNoise(act_dim, sigma, theta, dt, rng)
    if noise_type == "none":
        return ActionNoise(act_dim, rng)
    raise ValueError(f"unknown noise type {noise_type!r} (gaussian, ou or none)")


def scheduled_sigma(sigma: float, schedule, step: int) -> float:
    """The sigma of step ``step`` (0-based, the steps taken before it):
    that of the last [from_step, sigma] pair of ``schedule`` with from_step
    <= step, or ``sigma`` before the first (and for an empty schedule)."""
    for from_step, value in schedule:
        if step < from_step:
            break
        sigma = value
    return float(sigma)


def plan_action(agent, at_step: int, noise, uniform_unit) -> tuple[np.ndarray | None, np.ndarray]:
    """The normalised action of step ``at_step`` as (fixed action, None) in
    the warm-up, or (None, noise for the actor's action) after it (warm-up
    "actor" too).  ``noise()`` draws the exploration noise and
    ``uniform_unit()`` a uniform action in normalised units (warm-up
    "uniform"): the single-env loop passes its own streams, each env
    worker's lane its episode's (training/workers.py)."""
    d = agent.config
    schedule = getattr(d, "noise_schedule", None)
    if schedule and hasattr(noise, "sigma"):
        noise.sigma = scheduled_sigma(d.noise_sigma, schedule, at_step)
    if at_step < d.warmup_steps and d.warmup != "actor":
        if d.warmup == "zero":  # env action 0: for a residual env, the controller alone
            base = np.clip(agent.unscale_action(np.zeros(agent.act_dim)), -1.0, 1.0)
        else:  # "uniform"
            base = uniform_unit()
        return np.clip(base + noise(), -1.0, 1.0), None
    return None, noise()
