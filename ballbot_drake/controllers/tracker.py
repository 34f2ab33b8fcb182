""""tracker": a planned planar motion fed forward, with LQR tracking.

The plan (the bound's trajectory optimisation, ``bound.BoundResult``: times,
the planar state [theta, phi, theta', phi'] and the ball torque in the plane
of ``alpha_deg``) becomes the sagittal and coronal references (cos alpha,
sin alpha times it); the torque becomes the speed target that the drives'
loop turns into it, u_ff = -(R/r_w) phi'_ref - tau / ((R/r_w) k_v); the LQR
acts on the error.  After the plan: its end, at rest.

With ``yaw``, also the plan's torque about the body's axis (which the bound
may use to share the traction among the wheels): the yaw target is the
measured yaw speed plus ``spin_per_yaw`` times that torque (what the drives'
proportional loop turns into it).  Without it the yaw target is zero.

A plan is data a command does not take, so the CLI does not offer this
controller; ``bound.replay`` builds it.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..control.kinematics import virtual_from_motor
from ..control.lqr import design_lqr
from .base import Controller, ControllerPorts, register


class TrajectoryTracker(LeafSystem):
    """A discrete system at the balance period: inputs "planar_state" (8) and,
    with ``yaw``, "wheel_speed" (3); output "virtual_wheel_target" (3)."""

    def __init__(self, config, alpha_deg: float, plan, yaw: bool = False,
                 spin_per_yaw: float = 0.0):
        super().__init__()
        if yaw and plan.yaw_torque is None:
            raise ValueError("the trajectory has no yaw torque to replay")
        design = design_lqr(config)
        self._K = design.K.ravel()
        self._ratio = config.robot.ball_radius / config.robot.wheel_radius
        self._k_v = design.k_v
        a = math.radians(alpha_deg)
        self._ca, self._sa = math.cos(a), math.sin(a)
        self._plan, self._yaw = plan, yaw
        # The virtual wheel about the body's axis: its row of the motor-to-virtual map.
        self._spin_row = virtual_from_motor(config.robot)[2]
        self._spin_per_yaw = float(spin_per_yaw)
        self._x = self.DeclareVectorInputPort("planar_state", 8)
        self._w = self.DeclareVectorInputPort("wheel_speed", 3) if yaw else None
        self._held = self.DeclareDiscreteState(3)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.controller.period, 0.0, self._update)
        self.DeclareStateOutputPort("virtual_wheel_target", self._held)

    def _update(self, context, state):
        plan, t = self._plan, context.get_time()
        times = plan.time
        u_z = 0.0
        if t >= times[-1]:
            ref, tau = plan.state[:, -1].copy(), 0.0
            ref[2:] = 0.0
        else:
            ref = np.array([np.interp(t, times, plan.state[i]) for i in range(4)])
            tau = float(np.interp(t, times, plan.torque))
            if self._yaw:
                u_z = (float(self._spin_row @ self._w.Eval(context)) + self._spin_per_yaw
                       * float(np.interp(t, times, plan.yaw_torque)))
        u_ff = -self._ratio * ref[3] - tau / (self._ratio * self._k_v)
        x = self._x.Eval(context)
        u_s = self._ca * u_ff - self._K @ (x[0:4] - self._ca * ref)
        u_c = self._sa * u_ff - self._K @ (x[4:8] - self._sa * ref)
        state.get_mutable_discrete_state(self._held).set_value([u_s, u_c, u_z])


@register
@dataclass
class Tracker(Controller):
    """The plan ``plan`` in the plane of ``alpha_deg`` (see the module doc)."""

    name = "tracker"
    label = "bound's plan, tracked"
    summary = "a planned motion with LQR tracking"
    cli = False
    alpha_deg: float = 0.0
    plan: object = None
    yaw: bool = False
    spin_per_yaw: float = 0.0

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        if self.plan is None:
            raise ValueError("the tracker needs a plan (bound.replay builds it)")
        tracker = builder.AddNamedSystem("tracker", TrajectoryTracker(
            config, self.alpha_deg, self.plan, self.yaw, self.spin_per_yaw))
        builder.Connect(sensed.planar_state, tracker.GetInputPort("planar_state"))
        if self.yaw:
            builder.Connect(sensed.wheel_speed, tracker.GetInputPort("wheel_speed"))
        return ControllerPorts(virtual_target=tracker.get_output_port(0))
