""""lqr_free": the balance LQR with the ball's position free.

The LQR's command about the anchor nearest the ball in its cost-to-go,
u = -K (x - d v) with d minimising (x - d v)' S (x - d v) (v moves the ball
with the tilt kept), which is the linear gain u = -K P x
(``lqr.position_free_gain``): the same feedback on the tilt and the speeds
as the LQR, none on where the ball is.  It holds the ball where it is
instead of rolling it back to the origin: a recovery that has run the ball a
metre does not then spend the drives' torque on the way back, which is the
difference at the edge (docs/results.md).  It is the library controller's
LQR after a plan, and the base of the compound with
``controller.residual_base: lqr_free``.

Its maps run their episodes to the end: the certified region that stops a
recovered episode early (``settled.py``) is the LQR's about the origin.
"""

from dataclasses import dataclass

from .base import Controller, ControllerPorts, register
from .lqr import add_lqr


@register
@dataclass
class LqrFree(Controller):
    """The LQR about the anchor nearest the ball."""

    name = "lqr_free"
    label = "LQR, ball position free"
    summary = "the balance LQR about the anchor nearest the ball (holds it where it is)"

    def settled_stop(self, config) -> bool:
        return False  # the certified region is the LQR's about the origin

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        return ControllerPorts(virtual_target=add_lqr(builder, config, sensed,
                                                      position_free=True))
