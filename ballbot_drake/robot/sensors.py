"""Sensor noise: Gaussian noise on what the estimator reports (tilt, tilt
rate, ball velocity) and on the measured wheel speeds, drawn once per
balance period from a seeded generator (re-seeded when an episode starts,
so the same episode gets the same noise)."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..params import TruthParams


def has_noise(truth: TruthParams) -> bool:
    return any(v > 0 for v in (truth.tilt_noise_deg, truth.rate_noise_deg_s,
                               truth.velocity_noise, truth.wheel_speed_noise))


class NoisySensors(LeafSystem):
    """Inputs "planar_state" (8), "observation" (7), "wheel_speed" (3);
    outputs the same with noise, sampled every ``period`` seconds.

    planar_state per plane [theta, phi, theta', phi'] (tilt = theta + phi):
    tilt noise goes on phi, rate noise on phi', velocity noise v on theta'
    (v / R) and off phi' (so the tilt rate is unchanged by it).
    """

    def __init__(self, truth: TruthParams, period: float, ball_radius: float):
        super().__init__()
        self._sig = np.array([math.radians(truth.tilt_noise_deg),
                              math.radians(truth.rate_noise_deg_s),
                              truth.velocity_noise, truth.wheel_speed_noise])
        self._seed = int(truth.noise_seed)
        self._R = float(ball_radius)
        self._rng = np.random.default_rng(self._seed)
        self._inputs = [self.DeclareVectorInputPort(name, n) for name, n in
                        (("planar_state", 8), ("observation", 7), ("wheel_speed", 3))]
        self._states = [self.DeclareDiscreteState(n) for n in (8, 7, 3)]
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._sample)
        for name, index in zip(("planar_state", "observation", "wheel_speed"), self._states):
            self.DeclareStateOutputPort(name, index)

    def _sample(self, context, state):
        if context.get_time() == 0.0:
            self._rng = np.random.default_rng(self._seed)
        tilt, rate, vel = (self._rng.normal(0.0, s, 2) if s > 0 else np.zeros(2)
                           for s in self._sig[:3])
        wheel = (self._rng.normal(0.0, self._sig[3], 3) if self._sig[3] > 0
                 else np.zeros(3))
        x = self._inputs[0].Eval(context).copy()
        obs = self._inputs[1].Eval(context).copy()
        w = self._inputs[2].Eval(context) + wheel
        for plane in range(2):
            o = 4 * plane
            x[o + 1] += tilt[plane]
            x[o + 2] += vel[plane] / self._R
            x[o + 3] += rate[plane] - vel[plane] / self._R
        obs[0:2] += tilt
        obs[2:4] += rate
        obs[5:7] += vel
        for index, value in zip(self._states, (x, obs, w)):
            state.get_mutable_discrete_state(index).set_value(value)




def add_sensors(builder, config, ports: dict) -> dict:
    """``ports`` (output ports by name: "planar_state", "observation",
    "wheel_speed") through ``NoisySensors`` when ``config.truth`` has sensor
    noise; the same ports otherwise."""
    if not has_noise(config.truth):
        return ports
    noise = builder.AddNamedSystem("sensor_noise", NoisySensors(
        config.truth, config.controller.period, config.robot.ball_radius))
    for name, port in ports.items():
        builder.Connect(port, noise.GetInputPort(name))
    return {name: noise.GetOutputPort(name) for name in ports}
