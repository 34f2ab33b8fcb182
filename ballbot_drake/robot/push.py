"""A push: a horizontal force on the body's centre of mass, impulse /
duration for ``push_duration_s`` from ``push_time_s`` (an
``ExternallyAppliedSpatialForce``)."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from ..params import TruthParams


class Push(LeafSystem):
    """Output "spatial_forces": the push on ``body`` (a list of one
    ExternallyAppliedSpatialForce, empty outside the push).  ``set_direction``
    turns it (the robustness study pushes toward each episode's alpha)."""

    def __init__(self, truth: TruthParams, body):
        super().__init__()
        self._magnitude = truth.push_impulse / truth.push_duration_s
        self._start, self._end = truth.push_time_s, truth.push_time_s + truth.push_duration_s
        self._force = ExternallyAppliedSpatialForce()
        self._force.body_index = body.index()
        self._force.p_BoBq_B = body.default_com()
        self.set_direction(truth.push_direction_deg)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc)

    def set_direction(self, direction_deg: float) -> None:
        a = math.radians(direction_deg)
        self._force.F_Bq_W = SpatialForce(
            np.zeros(3), self._magnitude * np.array([math.cos(a), math.sin(a), 0.0]))

    def _calc(self, context, output):
        t = context.get_time()
        output.set_value([self._force] if self._start <= t < self._end else [])


def add_push(builder, truth: TruthParams, applied_force_input, body):
    """The push of ``truth`` on ``body`` into the plant's applied forces (its
    ``applied_force_input`` port, ``model.BallbotModel``), or None when
    ``truth.push_impulse`` is 0."""
    if truth.push_impulse <= 0:
        return None
    push = builder.AddNamedSystem("push", Push(truth, body))
    builder.Connect(push.get_output_port(), applied_force_input)
    return push
