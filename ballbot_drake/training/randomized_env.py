"""Domain randomisation: train on robots that differ from the model.

``draw_truths`` draws ``variants`` simulated robots from the ranges of a
``DomainRandomization`` (seeded); ``RandomizedEnv`` holds one
BallbotRecovery env per robot (each with its own diagram: a mass or a
friction is part of the plant) and runs each episode on one of them,
picked with the episode's seed.  The controllers, the observation and the
action are the nominal model's in every variant, so the policy sees one
task whose robot varies.
"""

import copy

import gymnasium as gym
import numpy as np

from ballbot_drake.params import Config, load_config, validate
from ballbot_drake.training.config import DR_FACTORS, DomainRandomization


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

    def __init__(self, dr: DomainRandomization, config: Config | str | None = None):
        from ballbot_drake.gym_env import BallbotRecoveryEnv

        base = config if isinstance(config, Config) else load_config(config)
        self.draws = draw_truths(dr)
        self.envs = [BallbotRecoveryEnv(variant_config(base, d)) for d in self.draws]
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
