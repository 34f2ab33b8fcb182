"""Speed-controlled DC motors: one speed loop per wheel under its limits.

Each drive tracks its target wheel speed with a proportional loop,
``tau = k (omega_target - omega)`` (at the wheel, after the gear), and the
torque it can give is bounded twice:

- by the supply voltage: a DC motor's torque falls linearly from the stall
  torque at rest to zero at the no-load speed when driving, and grows up to
  twice the stall torque when braking at speed (back EMF adds to the
  supply), so tau lies in tau_s * [-1 - omega/omega_0, 1 - omega/omega_0];
- by the driver's current limit: |tau| <= k_t I_max N eta.

``saturation`` decides how an infeasible set of three torques is brought
inside: "per_motor" clips each motor on its own (what three independent
drivers do; it skews the torque direction), "common_scale" scales all three
by one factor so the direction is kept (a coordinated driver).
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..params import MotorParams


def torque_bounds(motor: MotorParams, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper wheel-side torque bounds at wheel speeds omega."""
    stall = motor.stall_torque_out
    ratio = np.asarray(omega) / motor.no_load_speed
    limit = motor.current_torque_limit
    lower = np.maximum(stall * (-1.0 - ratio), -limit)
    upper = np.minimum(stall * (1.0 - ratio), limit)
    return lower, upper


def saturate(motor: MotorParams, desired: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The torques the drives actually give for the desired torques."""
    lower, upper = torque_bounds(motor, omega)
    clipped = np.clip(desired, lower, upper)
    if motor.saturation == "per_motor" or np.array_equal(clipped, desired):
        return clipped
    # common_scale: the largest s in [0, 1] with s * desired inside every
    # band; where a band excludes zero (beyond no-load speed) no scaling
    # helps and each motor is clipped.
    if np.any(lower > 0) or np.any(upper < 0):
        return clipped
    scale = 1.0
    for d, lo, hi in zip(desired, lower, upper):
        if d > hi:
            scale = min(scale, hi / d)
        elif d < lo:
            scale = min(scale, lo / d)
    return scale * desired


class MotorDrives(LeafSystem):
    """Three speed-controlled drives.

    Inputs: "target_speed" (3, rad/s at the wheel), "wheel_speed" (3, the hub
    joints' measured speeds).  Output: "torque" (3, N m, to the plant).
    """

    def __init__(self, motor: MotorParams):
        super().__init__()
        self._motor = motor
        # Plain floats: this runs at every plant step.
        self._gain = motor.speed_gain
        self._stall = motor.stall_torque_out
        self._inv_w0 = 1.0 / motor.no_load_speed
        self._limit = motor.current_torque_limit
        self._per_motor = motor.saturation == "per_motor"
        self._target = self.DeclareVectorInputPort("target_speed", 3)
        self._speed = self.DeclareVectorInputPort("wheel_speed", 3)
        self.DeclareVectorOutputPort("torque", BasicVector(3), self._calc_torque)

    def _calc_torque(self, context, output):
        if not self._per_motor:
            target = self._target.Eval(context)
            omega = self._speed.Eval(context)
            desired = self._gain * (target - omega)
            output.SetFromVector(saturate(self._motor, desired, omega))
            return
        # Python floats: the same double arithmetic as NumPy's, cheaper per
        # element, and this runs at every plant step.
        gain, stall, inv_w0, limit = self._gain, self._stall, self._inv_w0, self._limit
        tau = []
        for target, w in zip(self._target.Eval(context).tolist(),
                             self._speed.Eval(context).tolist()):
            t = gain * (target - w)
            hi = min(stall * (1.0 - w * inv_w0), limit)
            lo = max(stall * (-1.0 - w * inv_w0), -limit)
            tau.append(hi if t > hi else (lo if t < lo else t))
        output.SetFromVector(tau)
