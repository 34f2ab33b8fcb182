"""Balance the 3-D ballbot with a controller of your own instead of the LQR.

    python examples/custom_controller.py [--alpha 30] [--beta 6] [--duration 4]
    python examples/custom_controller.py --map     # its recovery map on a coarse grid

A controller is a small dataclass that adds its systems between the sensed
signals (``sensed.planar_state``, ``sensed.observation``,
``sensed.wheel_speed``) and the virtual-wheel target speeds [sagittal,
coronal, yaw] in rad/s (``ballbot_drake/controllers/base.py``).  Registered
with ``@register``, it runs everywhere the built-in ones do: ``EpisodeRunner``,
``run_map``, robustness, the commands' ``--controller``.  Here a hand-tuned
PD law on the body tilt (plus a little ball-velocity damping); swap in your
own.
"""

import argparse
import math
import tempfile
from dataclasses import dataclass

from pydrake.systems.framework import BasicVector, LeafSystem

from ballbot_drake.controllers import Controller, ControllerPorts, register
from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.params import load_config
from ballbot_drake.recovery import EpisodeRunner


class TiltPD(LeafSystem):
    """u = kp * tilt + kd * tilt_rate + kv * ball_rate, per plane (rad/s)."""

    def __init__(self, kp, kd, kv):
        super().__init__()
        self.gains = (kp, kd, kv)
        self.DeclareVectorInputPort("planar_state", 8)
        self.DeclareVectorOutputPort("virtual_wheel_target", BasicVector(3), self._calc)

    def _calc(self, context, output):
        x = self.get_input_port(0).Eval(context)
        kp, kd, kv = self.gains
        u = []
        for theta, phi, theta_dot, phi_dot in (x[0:4], x[4:8]):
            tilt, tilt_rate = theta + phi, theta_dot + phi_dot
            u.append(kp * tilt + kd * tilt_rate + kv * theta_dot)
        output.SetFromVector([u[0], u[1], 0.0])


@register
@dataclass
class TiltPDController(Controller):
    """The PD law as a controller of the diagram."""

    name = "tilt_pd"
    label = "tilt PD"
    summary = "a hand-tuned PD law on the tilt (examples/custom_controller.py)"
    kp: float = 260.0
    kd: float = 60.0
    kv: float = 10.0

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        pd = builder.AddNamedSystem("tilt_pd", TiltPD(self.kp, self.kd, self.kv))
        builder.Connect(sensed.planar_state, pd.get_input_port(0))
        return ControllerPorts(virtual_target=pd.get_output_port(0))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, default=30.0)
    parser.add_argument("--beta", type=float, default=6.0)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--map", action="store_true",
                        help="map the controller on a coarse grid (1-2 minutes) instead")
    args = parser.parse_args(argv)

    config = load_config()
    if args.map:
        spec = make_spec(config, "tilt_pd", Grid(60.0, 12.0, 3.0), args.duration)
        with tempfile.TemporaryDirectory() as out:
            summary = run_map(config, spec, out, workers=1).summary()
        print(f"recovered {summary['recovered_cells']} of {summary['cells']} tilts, edge by "
              f"direction: {summary['recovery_edge_by_alpha']}")
        return 0
    runner = EpisodeRunner(config, "tilt_pd")
    result = runner.run(args.alpha, args.beta, args.duration)
    traj = result.trajectory
    for t in (0.5 * k for k in range(1, int(args.duration / 0.5) + 1)):
        if t > result.sim_time_s + 1e-9:
            break
        i = min(int(round(t / 0.01)), traj.time.size - 1)
        print(f"t = {t:4.1f} s   beta = {math.degrees(traj.beta[i]):6.2f} deg")
    if result.fell:
        print(f"fell ({result.fall_reason}) at {result.fall_time_s:.2f} s")
        return 1
    print("balanced" if result.recovered else "not settled")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
