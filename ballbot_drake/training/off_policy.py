"""What an off-policy algorithm is to the training: ``OffPolicyAlgorithm``.

The step loops (``sync_loop``, ``pipelined_loop``, ``worker_loop``), the
checkpoints and the policy files call an algorithm through the handful of
names below and nothing else, so a new algorithm (TD3, SAC, ...) is one
module with a subclass, plus its line in ``algorithms.ALGORITHMS``: the
replay buffer, the loops, the env workers, the evaluation, checkpoint.pt and
the policy file are the same for all.

An algorithm is built by ``train`` as ``cls(obs_dim, act_dim, action_low,
action_high, hyper_parameters, noise_rng=..., canonical_frame=...)``, where
``hyper_parameters`` is the TrainingConfig section named by the class's
``config_section`` ("ddpg": ``DDPGConfig``).  Besides the algorithm's own
fields, the loops read these from it (so a section has them all):
``batch_size``, ``buffer_size``, ``learning_starts``,
``gradient_steps_per_env_step``, ``warmup``, ``warmup_steps``,
``symmetry_augmentation``, ``wedge_blend``, and, for ``make_noise``,
``noise_type``, ``noise_sigma``, ``noise_theta``, ``noise_dt``.

Actions are normalised: the actor acts in [-1, 1] per component and the
replay buffer stores that; ``scale_action`` maps it to the env's Box.
"""

from abc import ABC, abstractmethod

import numpy as np
import torch
from torch import nn

from ballbot_drake.actions import scale_action, unscale_action
from ballbot_drake.networks import Actor
from ballbot_drake.training.noise import ActionNoise, make_noise
from ballbot_drake.training.numpy_actor import NumpyActor, numpy_actor
from ballbot_drake.training.replay import Batch
from ballbot_drake.training.wedge_actor import applied_actor


class OffPolicyAlgorithm(ABC):
    """The protocol (see the module's docstring).  A subclass sets, in its
    ``__init__``:

    - ``actor``: the deterministic ``Actor``, what policy files save;
    - ``policy``: the network it acts with, ``actor`` as the environment's
      controller applies it (``applied_actor``: the actor itself, or blended
      across the canonical wedge's edges);
    - ``noise``: its exploration noise (``make_noise``), reset at each
      episode's start, drawn once per step by the loops;
    - ``n_updates`` (the updates done) and ``actor_version`` (incremented at
      every change of the actor's weights: the loops send an env's process a
      new copy of the actor when it changed);

    and defines ``update``, ``state_dict`` and ``load_state_dict``.
    """

    config_section = ""  # the TrainingConfig field of its hyper-parameters, e.g. "ddpg"

    actor: Actor
    policy: nn.Module
    noise: ActionNoise
    n_updates: int
    actor_version: int

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high, config,
                 noise_rng: np.random.Generator | None = None, canonical_frame=None):
        """Checks and keeps the Box bounds and the hyper-parameters; the
        subclass builds its networks and ``self.noise`` (from ``noise_rng``)."""
        self.config = config
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        self.action_low = np.asarray(action_low, dtype=np.float64).reshape(act_dim)
        self.action_high = np.asarray(action_high, dtype=np.float64).reshape(act_dim)
        if not (np.all(np.isfinite(self.action_low)) and np.all(np.isfinite(self.action_high))
                and np.all(self.action_high > self.action_low)):
            raise ValueError(f"{type(self).__name__} needs a Box action space with finite "
                             "bounds, low < high")
        self.canonical_frame = canonical_frame

    # ---- actions ---------------------------------------------------------

    def scale_action(self, unit_action: np.ndarray) -> np.ndarray:
        """[-1, 1] -> [low, high]."""
        return scale_action(unit_action, self.action_low, self.action_high)

    def unscale_action(self, action: np.ndarray) -> np.ndarray:
        """[low, high] -> [-1, 1]."""
        return unscale_action(action, self.action_low, self.action_high)

    @torch.no_grad()
    def act_unit(self, obs: np.ndarray, noise: bool | np.ndarray = False) -> np.ndarray:
        """The policy's normalised action (float64), plus noise, clipped: a draw
        of the algorithm's noise process if ``noise`` is True, or the sample given."""
        obs_t = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        action = self.policy(obs_t).numpy().astype(np.float64)
        if isinstance(noise, (bool, np.bool_)):
            noise = self.noise() if noise else None
        if noise is not None:
            action = np.clip(action + noise, -1.0, 1.0)
        return action

    def act(self, obs: np.ndarray, noise: bool = False) -> np.ndarray:
        """The action in the environment's units."""
        return self.scale_action(self.act_unit(obs, noise))

    def remote_actor(self) -> NumpyActor:
        """A copy of the acting policy for an env's own process (NumPy, picklable,
        with ``act_unit(obs, noise)`` as here): ``train.async_env`` and the env
        workers act with it.  The plain actor: ``wedge_blend`` acts in the
        loop's own env only."""
        return numpy_actor(self.actor)

    def make_noise(self, rng: np.random.Generator) -> ActionNoise:
        """An exploration noise process as the hyper-parameters say, drawing
        from ``rng``: the algorithm's own, and each env worker's episodes'."""
        c = self.config
        return make_noise(c.noise_type, self.act_dim, c.noise_sigma, c.noise_theta, c.noise_dt,
                          rng)

    def applied(self, actor: nn.Module) -> nn.Module:
        """``actor`` as the environment's controller applies it (``policy``, and
        any target network that stands for it): see ``wedge_actor.applied_actor``."""
        return applied_actor(actor, getattr(self.config, "wedge_blend", False),
                             self.canonical_frame)

    # ---- learning and saving ---------------------------------------------

    @abstractmethod
    def update(self, batch: Batch) -> dict:
        """One gradient update from a minibatch; returns the losses (plain
        floats, by name: progress.csv's columns)."""

    @abstractmethod
    def state_dict(self) -> dict:
        """Everything the algorithm needs to go on exactly (networks, targets,
        optimisers, noise, counters), as tensors and plain values."""

    @abstractmethod
    def load_state_dict(self, state: dict) -> None:
        """The inverse of ``state_dict``; counts as a change of the actor."""


@torch.no_grad()
def soft_update(target: list[torch.Tensor], source: list[torch.Tensor], tau: float) -> None:
    """target <- tau * source + (1 - tau) * target, in place."""
    torch._foreach_mul_(target, 1.0 - tau)
    torch._foreach_add_(target, source, alpha=tau)
