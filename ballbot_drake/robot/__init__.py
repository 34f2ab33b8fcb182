"""The robot's side of the diagram: what the real robot adds to the model.

The controllers never read these settings (``params.TruthParams``, config
section ``truth``); the truth factors on masses, friction and the drives are
applied to the simulated robot's configuration by ``params.truth_config``.

- ``sensors.py``  sensor noise (``NoisySensors``, ``add_sensors``)
- ``delay.py``    the loop's delay on the drives' targets (``add_delay``)
- ``push.py``     a push on the body (``Push``, ``add_push``)
"""

from ..params import TruthParams
from .delay import add_delay
from .push import Push, add_push
from .sensors import NoisySensors, add_sensors, has_noise

__all__ = ["NoisySensors", "Push", "add_delay", "add_push", "add_sensors", "has_noise",
           "symmetry_refusal"]


def symmetry_refusal(truth: TruthParams) -> str | None:
    """Why the simulated robot's extras pick a direction (None: they do not)."""
    t = truth
    if any((t.tilt_noise_deg, t.rate_noise_deg_s, t.velocity_noise, t.wheel_speed_noise)):
        return "the sensor noise (truth.*_noise) differs from direction to direction"
    if t.push_impulse > 0 and not t.push_along_alpha:
        return "the push (truth.push_impulse) has a direction of its own"
    return None
