""""passive": the drives off, zero torque at every wheel (the robot falls)."""

from dataclasses import dataclass

from .base import Controller, ControllerPorts, register


@register
@dataclass
class Passive(Controller):
    """No controller: the diagram holds the motors' torque at zero."""

    name = "passive"
    label = "passive"
    summary = "drives off"

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        return ControllerPorts(virtual_target=None)
