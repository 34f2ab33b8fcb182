"""The trained policy inside the Drake diagram, and the agent's interface.

The agent sees the estimator's observation divided by ``OBSERVATION_SCALE``
(so that every component is of order one) and acts in [-1, 1]^2; an action
a is the residual virtual-wheel target speed a * ``gym.action_amplitude``,
sagittal and coronal (the paper sets the action's amplitude to about the
largest speed the motors reach in the task).  The gym adapter (``gym_env``) and
``PolicySystem`` both use the two functions below, so a policy acts the same
in training and inside the diagram.
"""

from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from .control.residual_gate import residual_gate
from .estimator import OBSERVATION_NAMES
from .params import Config
from .symmetry import CanonicalFrame

if TYPE_CHECKING:
    from .policy_file import Policy

__all__ = [
    "OBSERVATION_SCALE",
    "canonical_frame",
    "Policy",  # noqa: F822 (these three: __getattr__ below)
    "PolicyFileError",  # noqa: F822
    "PolicySystem",
    "load_policy",  # noqa: F822
    "normalize_observation",
    "residual_scale",
]

_FROM_POLICY_FILE = ("Policy", "PolicyFileError", "load_policy")


def __getattr__(name: str):
    """The policy file's names, imported on first use: ``policy_file`` needs
    torch (1.8 s to import), which the simulation, the maps of controllers
    without a policy and the training's env processes do without."""
    if name in _FROM_POLICY_FILE:
        from . import policy_file

        return getattr(policy_file, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# tilt (rad), tilt rate (rad/s), height z (m), ball velocity (m/s)
OBSERVATION_SCALE = np.array([0.2, 0.2, 1.0, 1.0, 0.01, 0.5, 0.5])
assert len(OBSERVATION_SCALE) == len(OBSERVATION_NAMES)


def normalize_observation(observation: np.ndarray) -> np.ndarray:
    return np.asarray(observation, dtype=float) / OBSERVATION_SCALE


def residual_scale(config: Config) -> float:
    """rad/s of virtual-wheel target speed per unit of action."""
    return config.gym.action_amplitude


def canonical_frame(config: Config, centre_deg: float | None) -> CanonicalFrame | None:
    """The canonical wedge centred on ``centre_deg`` for the config's wheels
    (``symmetry``), or None (the robot's frame) for None."""
    if centre_deg is None:
        return None
    try:
        return CanonicalFrame(config.robot.wheel_azimuths_deg, centre_deg,
                              config.controller.residual_wedge_blend_deg)
    except ValueError as err:
        from .policy_file import PolicyFileError

        raise PolicyFileError(f"the policy acts in a canonical wedge this robot does not "
                              f"have: {err}") from None


class PolicySystem(LeafSystem):
    """The actor as a sampled controller.

    Input "observation" (the estimator's, physical units); output "residual"
    (2, rad/s).  Every ``controller.residual_period`` it runs the actor on the
    normalised observation and holds the scaled action, sampling with an
    unrestricted update so that the plant sees the new residual at once (as
    in a gym step, see ``control.sample_hold``); the residual fades out
    near upright (``control.residual_gate``, as in training).  The actor
    acts in the frame it was trained in, which its file records
    (``Policy.residual_wedge_deg``: a canonical wedge, ``symmetry``,
    or None, the robot's frame; files from before the option: the robot's).
    A non-finite action stops
    the simulation (``failed`` is then True) and the residual is set to zero.
    """

    def __init__(self, policy: "Policy", config: Config | None = None):
        from .policy_file import PolicyFileError

        super().__init__()
        config = config or Config()
        policy.check_observation_size(len(OBSERVATION_NAMES))
        if policy.act_dim != 2:
            raise PolicyFileError(f"policy gives actions of size {policy.act_dim}; the "
                                  "ballbot residual has 2 (sagittal, coronal)")
        self.policy = policy
        self._scale = residual_scale(config)
        self._gate_deg = config.controller.residual_gate_deg
        self._gate_rate_s = config.controller.residual_gate_rate_s
        # The frame the policy was trained in (its file says), not the config's.
        self._frame = canonical_frame(config, policy.residual_wedge_deg)
        self.failed = False
        self._obs = self.DeclareVectorInputPort("observation", len(OBSERVATION_NAMES))
        self._held = self.DeclareDiscreteState(2)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            config.controller.residual_period, 0.0, self._update)
        self.DeclareStateOutputPort("residual", self._held)

    def reset_failure(self) -> None:
        self.failed = False

    def action(self, observation: np.ndarray) -> np.ndarray:
        """The actor's action (in [-1, 1]) for a physical observation."""
        return self.policy.act(normalize_observation(observation))

    def _update(self, context, state):
        observation = self._obs.Eval(context)
        if self._frame is None:
            action = self.action(observation)
        else:
            action = self._frame.act(self.action, observation)
        held = state.get_mutable_discrete_state(self._held)
        if not np.all(np.isfinite(action)):
            self.failed = True
            held.set_value(np.zeros(2))
            return EventStatus.ReachedTermination(self, "the policy gave a non-finite action")
        gain = self._scale * residual_gate(observation, self._gate_deg, self._gate_rate_s)
        held.set_value(gain * np.asarray(action, dtype=float))
        return EventStatus.Succeeded()
