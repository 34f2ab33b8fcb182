"""The balance controllers, one module each, and their registry.

- ``base.py``      ``Controller``, ``ControllerPorts``, ``Sensed``; ``register``,
                   ``get``, ``make``, ``names``, ``label``
- ``passive.py``   "passive": drives off
- ``lqr.py``       "lqr": the balance LQR
- ``lqr_free.py``  "lqr_free": the balance LQR with the ball's position free
- ``compound.py``  "compound": the LQR plus the learned residual
- ``mpc.py``       "mpc": the constrained MPC
- ``tracker.py``   "tracker": a planned motion (the bound's) with LQR tracking
- ``library.py``   "library": a library of optimal recoveries tracked by TVLQR
- ``plan_torques.py`` "plan_torques": a plan's motor torques, open loop (a diagnostic)
- ``external.py``  "external": a controller of your own, connected from outside

A new controller is a module with a ``@register``-ed ``Controller`` subclass;
importing it registers it (the built-in ones are imported here).
"""

# The built-in controllers, registered on import in the order the commands list them.
# isort: off
from . import passive, lqr, lqr_free, compound, mpc  # noqa: F401
from . import tracker, plan_torques, library, external  # noqa: F401
# isort: on
from .base import (
    Controller,
    ControllerError,
    ControllerPorts,
    Sensed,
    get,
    label,
    make,
    names,
    register,
)

__all__ = ["Controller", "ControllerError", "ControllerPorts", "Sensed", "get", "label", "make",
           "names", "register"]
