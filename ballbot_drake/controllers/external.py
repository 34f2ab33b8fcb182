""""external": a controller of your own.  The virtual-wheel targets
[sagittal, coronal, yaw] (rad/s) are an input port of the diagram, exported
as "virtual_wheel_target", or connected by ``attach``
(examples/custom_controller.py)."""

from collections.abc import Callable
from dataclasses import dataclass

from pydrake.systems.primitives import PassThrough

from .base import Controller, ControllerPorts, register


@register
@dataclass
class External(Controller):
    """``attach(builder, handles)``, when given, adds your systems and connects
    them to ``handles.residual_input`` (``EpisodeRunner`` calls it after the
    robot is built); without it the input is exported."""

    name = "external"
    label = "external"
    summary = "a controller of your own, connected from outside"
    cli = False
    attach: Callable | None = None

    def episode_refusal(self) -> str | None:
        if self.attach is None:
            return "the external controller needs attach(builder, handles)"
        return None

    def connect(self, builder, handles) -> None:
        if self.attach is not None:
            self.attach(builder, handles)
            handles.residual_input = None  # connected, not exported

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        target = builder.AddNamedSystem("virtual_wheel_target", PassThrough(3))
        return ControllerPorts(virtual_target=target.get_output_port(),
                               inputs={"virtual_wheel_target": target.get_input_port()})
