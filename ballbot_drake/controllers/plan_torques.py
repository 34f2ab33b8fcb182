""""plan_torques": a plan's motor torques, open loop (a diagnostic).

The bound's plan (``bound.BoundResult``) in the plane of ``alpha_deg`` gives
each drive's torque along the motion (``bound.WheelLoads``: torque_i = r_w
F_i, from the planar torque and, where the plan used one, the torque about
the body's axis).  Each control period this controller sets every drive's
speed target to its measured speed plus torque / k (k the drives'
proportional gain), so the drives give the plan's torques, within their
limits, without any feedback on the tilt.  After the plan: no torque.

It shows whether the 3-D robot moves as the plan says when given the plan's
torques (``benchmarks/bound_replay_causes.py``); it does not balance.  A plan
is data a command does not take, so the CLI does not offer it.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..control.kinematics import virtual_from_motor
from .base import Controller, ControllerPorts, register


class PlanTorques(LeafSystem):
    """Input "wheel_speed" (3); output "virtual_wheel_target" (3)."""

    def __init__(self, config, motor_torques: np.ndarray, times: np.ndarray):
        super().__init__()
        self._torques = np.asarray(motor_torques, dtype=float)  # 3 x knots
        self._times = np.asarray(times, dtype=float)
        self._virtual = virtual_from_motor(config.robot)
        self._gain = config.motor.speed_gain
        self._w = self.DeclareVectorInputPort("wheel_speed", 3)
        self._held = self.DeclareDiscreteState(3)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.controller.period, 0.0, self._update)
        self.DeclareStateOutputPort("virtual_wheel_target", self._held)

    def _update(self, context, state):
        t = context.get_time()
        if t >= self._times[-1]:
            torque = np.zeros(3)
        else:
            torque = np.array([np.interp(t, self._times, row) for row in self._torques])
        target = self._virtual @ (self._w.Eval(context) + torque / self._gain)
        state.get_mutable_discrete_state(self._held).set_value(target)


@register
@dataclass
class PlanTorquesController(Controller):
    """The motor torques ``motor_torques`` (3 x len(times)) at ``times``."""

    name = "plan_torques"
    label = "plan's torques, open loop"
    summary = "a plan's motor torques without feedback (a diagnostic)"
    cli = False
    motor_torques: object = None
    times: object = None

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        if self.motor_torques is None or self.times is None:
            raise ValueError("plan_torques needs motor_torques and times "
                             "(bound.plan_motor_torques gives them)")
        system = builder.AddNamedSystem("plan_torques", PlanTorques(
            config, self.motor_torques, self.times))
        builder.Connect(sensed.wheel_speed, system.GetInputPort("wheel_speed"))
        return ControllerPorts(virtual_target=system.get_output_port(0))
