""""mpc": the constrained MPC (``control.mpc``) in the LQR's place, solved at
every balance period on the planar model with the drives' limits."""

from dataclasses import dataclass

from ..control.mpc import MpcController
from .base import Controller, ControllerPorts, register


@register
@dataclass
class Mpc(Controller):
    """The MPC of config section ``mpc``; ``stats`` gives its solve times."""

    name = "mpc"
    label = "MPC"
    summary = "the constrained MPC (config section mpc)"

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        mpc = builder.AddNamedSystem("mpc", MpcController(config))
        builder.Connect(sensed.planar_state, mpc.GetInputPort("planar_state"))
        builder.Connect(sensed.wheel_speed, mpc.GetInputPort("wheel_speed"))
        return ControllerPorts(virtual_target=mpc.get_output_port(), systems={"mpc": mpc})

    def reset(self, ports) -> None:
        ports.systems["mpc"].problem.reset()

    def stats(self, ports) -> dict:
        return ports.systems["mpc"].problem.stats()
