"""The residual fades out near upright, so the compound controller rests.

The residual (the policy's, or the RL action in training) is multiplied by

    g = min(1, (beta^2 + (T beta')^2) / beta_g^2),

beta = |tilt vector| = the inclination, beta' = |tilt rate vector|, sampled
with it (T = ``controller.residual_gate_rate_s``, 0 by default: the gate
then reads the tilt alone).  With T > 0 the residual also acts in full while
the robot swings fast through upright, and still vanishes at rest.  Beyond
beta_g (``controller.residual_gate_deg``) the
residual acts in full; below it, it fades quadratically and is zero upright.
So the closed loop's linearisation at rest is the LQR's alone, whatever the
policy outputs there: the compound controller comes to rest as the LQR
does, and the residual is left to act in the large.  beta_g = 0 turns the
gate off (the paper's compound controller: LQR plus the raw residual).
"""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem


def residual_gate(observation, gate_deg: float, rate_s: float = 0.0) -> float:
    """g in [0, 1] for an estimator observation [tilt_x, tilt_y, rate_x,
    rate_y, ...] (rad, rad/s); ``rate_s`` weighs the tilt rate (s)."""
    if gate_deg <= 0:
        return 1.0
    tx, ty = float(observation[0]), float(observation[1])
    size_sq = tx * tx + ty * ty
    if rate_s > 0:
        rx, ry = float(observation[2]), float(observation[3])
        size_sq += rate_s * rate_s * (rx * rx + ry * ry)
    ratio_sq = size_sq / math.radians(gate_deg) ** 2
    return ratio_sq if ratio_sq < 1.0 else 1.0


class GatedResidualHold(LeafSystem):
    """Inputs "u" (the residual, 2) and "observation" (the estimator's);
    output "y": g(observation) u, sampled every ``period`` seconds with an
    unrestricted update (so the plant sees it at once, as in
    ``sample_hold``)."""

    def __init__(self, period: float, gate_deg: float, size: int = 2, obs_size: int = 7,
                 rate_s: float = 0.0):
        super().__init__()
        self._gate_deg = float(gate_deg)
        self._rate_s = float(rate_s)
        self._u = self.DeclareVectorInputPort("u", size)
        self._obs = self.DeclareVectorInputPort("observation", obs_size)
        self._state = self.DeclareDiscreteState(np.zeros(size))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._sample)
        self.DeclareStateOutputPort("y", self._state)

    def _sample(self, context, state):
        gain = residual_gate(self._obs.Eval(context), self._gate_deg, self._rate_s)
        state.get_mutable_discrete_state(self._state).set_value(gain * self._u.Eval(context))
