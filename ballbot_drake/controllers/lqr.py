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


# The ball's angle moved with the tilt kept: [theta, phi] -> [theta + d, phi - d].
BALL_SHIFT = np.array([1.0, -1.0, 0.0, 0.0])


def position_free_gain(K: np.ndarray, S: np.ndarray) -> np.ndarray:
    """The LQR's gain about the anchor nearest the state: u = -K (x - d v) with
    d minimising (x - d v)' S (x - d v) (v: ``BALL_SHIFT``), which is linear in x,
    u = -K P x, P = I - v (S v)' / (v' S v).  It holds the ball where it is: no
    feedback on the ball's position, only on the tilt and the speeds (the
    library controller's LQR after a plan, ``library.py``)."""
    Sv = S @ BALL_SHIFT
    P = np.eye(4) - np.outer(BALL_SHIFT, Sv) / float(BALL_SHIFT @ Sv)
    return np.asarray(K, float).reshape(1, 4) @ P


def add_lqr(builder, config, sensed, position_free: bool = False):
    """The sample-and-hold and the gain; returns the gain's output port (3).
    ``position_free``: the gain about the nearest anchor (``position_free_gain``)."""
    design = design_lqr(config)
    hold = builder.AddNamedSystem("sample", SampleAndHold(config.controller.period, 8))
    builder.Connect(sensed.planar_state, hold.get_input_port())
    K = position_free_gain(design.K, design.S) if position_free else design.K
    lqr = builder.AddNamedSystem("lqr", MatrixGain(lqr_gain_matrix(K)))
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
