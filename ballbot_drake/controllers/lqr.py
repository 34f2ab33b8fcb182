""""lqr": the balance LQR designed on Drake's linearisation of the planar
model (``control.lqr.design_lqr``), in both planes, at the balance period.

The gain acts on the sampled planar state: per plane
[theta, phi, theta', phi'] -> -K x, the virtual wheel's target speed; the
yaw target is zero (the drives hold the ball from spinning about the body's
axis).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import MatrixGain

from ..control import SampleAndHold, design_lqr
from .base import Controller, ControllerPorts, register


def lqr_gain_matrix(K: np.ndarray) -> np.ndarray:
    """3 x 8: the planar gain in both planes; the yaw wheel target is zero."""
    G = np.zeros((3, 8))
    G[0, 0:4] = -K.ravel()
    G[1, 4:8] = -K.ravel()
    return G


def add_lqr(builder, config, sensed):
    """The sample-and-hold and the gain; returns the gain's output port (3)."""
    design = design_lqr(config)
    hold = builder.AddNamedSystem("sample", SampleAndHold(config.controller.period, 8))
    builder.Connect(sensed.planar_state, hold.get_input_port())
    lqr = builder.AddNamedSystem("lqr", MatrixGain(lqr_gain_matrix(design.K)))
    builder.Connect(hold.get_output_port(), lqr.get_input_port())
    return lqr.get_output_port()


@register
@dataclass
class Lqr(Controller):
    """The LQR alone."""

    name = "lqr"
    label = "LQR"
    summary = "the balance LQR"

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        return ControllerPorts(virtual_target=add_lqr(builder, config, sensed))
