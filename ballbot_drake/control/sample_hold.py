"""A sample-and-hold whose new sample reaches a discrete plant at once.

Drake's ZeroOrderHold samples with a discrete update; a discrete
MultibodyPlant updating at the same instant reads the hold's *previous*
value, so the controller's latency would be one plant step and the closed
loop would change with the plant's time step.  This hold samples with an
*unrestricted* update, which the Simulator applies before the discrete
updates of the same instant: the plant sees the sample taken at t_k from
t_k on, whatever its time step (a zero-latency controller, as the planar
design model assumes).

This needs a plant that advances with a *discrete* update, i.e. one with
live output ports (``model.plant_config``): with Drake's default sampled
output ports the plant advances with an unrestricted update as well, the
two are applied together, and the plant reads the previous sample
(``tests/test_holds.py``).
"""

import numpy as np
from pydrake.systems.framework import LeafSystem


class SampleAndHold(LeafSystem):
    """Input "u" sampled every ``period`` seconds; output "y" holds it."""

    def __init__(self, period: float, size: int, initial: np.ndarray | None = None):
        super().__init__()
        self._size = size
        self._u = self.DeclareVectorInputPort("u", size)
        initial = np.zeros(size) if initial is None else np.asarray(initial, float)
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._sample)
        self.DeclareStateOutputPort("y", self._state)

    def _sample(self, context, state):
        state.get_mutable_discrete_state(self._state).set_value(self._u.Eval(context))
