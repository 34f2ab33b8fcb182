"""The full-state "virtual sensor" (the paper assumes full state is known).

It reads the plant's state and reports, in the body's *heading frame* H (the
world frame turned by the body's yaw, so that the sagittal plane stays the
body's x-z plane when the robot turns):

- "planar_state" (8): the paper's state in the sagittal then the coronal
  plane, [theta, phi, theta', phi'] each, theta = ball position / R and
  phi = tilt - theta (the body's angle relative to the ball);
- "tilt" (3): [tilt_x, tilt_y, beta]: the tilt vector (length beta, toward
  where the body leans; ``tilt_vector``) in H, and the inclination beta
  between the body axis and the vertical, in rad;
- "observation" (7): the RL observation [tilt_x, tilt_y, tilt_x', tilt_y',
  z, ball_vx, ball_vy] in rad, rad/s, m and m/s (see ``OBSERVATION_NAMES``);
- "ball_offset" (1): the distance between the body frame's origin and the
  ball centre, 0 while the ball sits in the wheels;
- "height" (1): z, the body origin's height above the floor minus the ball
  radius: about -2 mm standing (the ball's sink), falling when the ball is
  pushed out.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

OBSERVATION_NAMES = (
    "tilt_x", "tilt_y", "tilt_rate_x", "tilt_rate_y", "height", "ball_vx", "ball_vy",
)


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion [w, x, y, z] (Drake's order)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class StateIndex:
    """Where the ball's and the body's free-body states sit in x = [q; v]."""

    def __init__(self, plant, ball, body):
        nq = plant.num_positions()
        self.size = nq + plant.num_velocities()
        self.ball_q = ball.floating_positions_start()
        self.body_q = body.floating_positions_start()
        self.ball_v = nq + ball.floating_velocities_start_in_v()
        self.body_v = nq + body.floating_velocities_start_in_v()

    def body_rotation(self, x):
        return quaternion_to_rotation(x[self.body_q:self.body_q + 4])

    def body_position(self, x):
        return x[self.body_q + 4:self.body_q + 7]

    def ball_position(self, x):
        return x[self.ball_q + 4:self.ball_q + 7]

    def body_angular_velocity(self, x):
        return x[self.body_v:self.body_v + 3]

    def ball_velocity(self, x):
        return x[self.ball_v + 3:self.ball_v + 6]


def inclination(R_WB: np.ndarray) -> float:
    """beta: angle between body z and world z, in rad."""
    return math.acos(max(-1.0, min(1.0, R_WB[2, 2])))


def tilt_vector(bx: float, by: float, bz: float, bdx: float, bdy: float,
                bdz: float) -> tuple[float, float, float, float]:
    """The tilt as a horizontal vector and its rate, from the body axis b.

    The tilt vector is beta (b_x, b_y) / |b_xy|: length beta, pointing where
    the body leans.  It is the swing rotation's exponential coordinates
    turned by 90 degrees, so it turns with the robot: the robot turned by
    120 degrees has its tilt vector turned by 120 degrees, and the
    controller sees the same problem in every direction.  (The projected
    angles atan2(b_x, b_z), atan2(b_y, b_z) agree to first order but are
    not a vector: at 12 degrees toward 45 degrees they read 8.55 each, at 12
    toward 0 they read 12 and 0.)  Returns (tilt_x, tilt_y, rate_x, rate_y)
    from b and its rate b' (unit b; b' perpendicular to b).

    With rho = |b_xy| = sin(beta), tilt = f (b_x, b_y), f = beta / rho, and
    tilt' = f b_xy' + f'(beta) beta' b_xy with beta' = -b_z' / rho, i.e.
    tilt' = f b_xy' - g b_z' b_xy, g = (rho - beta b_z) / rho^3; near upright
    both use their series (f = 1 + beta^2/6, g = 1/3 + 2 beta^2/15).
    """
    rho = math.sqrt(bx * bx + by * by)
    beta = math.atan2(rho, bz)
    if beta < 1e-4:
        b2 = beta * beta
        f = 1.0 + b2 / 6.0
        g = 1.0 / 3.0 + 2.0 * b2 / 15.0
    else:
        f = beta / rho
        g = (rho - beta * bz) / (rho * rho * rho)
    return (f * bx, f * by, f * bdx - g * bdz * bx, f * bdy - g * bdz * by)


def estimate(index: StateIndex, x: np.ndarray, ball_radius: float) -> dict:
    """Every quantity the estimator reports, from one plant state."""
    qw, qx, qy, qz = x[index.body_q:index.body_q + 4]
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
    # The body axis b = R_WB e_z, and the heading yaw: the twist angle of
    # the swing-twist split R_WB = R_swing(e_z -> b) R_z(yaw).
    bx_w = 2 * (qx * qz + qw * qy)
    by_w = 2 * (qy * qz - qw * qx)
    bz = 1 - 2 * (qx * qx + qy * qy)
    yaw = math.remainder(2 * math.atan2(qz, qw), 2 * math.pi)
    c, s = math.cos(yaw), math.sin(yaw)
    bx, by = c * bx_w + s * by_w, -s * bx_w + c * by_w  # in H
    v = index.body_v
    wx_w, wy_w = x[v], x[v + 1]
    wx, wy = c * wx_w + s * wy_w, -s * wx_w + c * wy_w
    # Rate of b seen from the heading frame, which turns at the yaw rate
    # (about w_z for moderate tilt): b' = (w - w_z e_z) x b.
    bdx = wy * bz
    bdy = -wx * bz
    bdz = wx * by - wy * bx
    tilt_x, tilt_y, rate_x, rate_y = tilt_vector(bx, by, bz, bdx, bdy, bdz)
    pb = index.ball_q + 4
    px_w, py_w, pz_ball = x[pb], x[pb + 1], x[pb + 2]
    vb = index.ball_v + 3
    vx_w, vy_w = x[vb], x[vb + 1]
    r = ball_radius
    theta_x = (c * px_w + s * py_w) / r
    theta_y = (-s * px_w + c * py_w) / r
    vx, vy = c * vx_w + s * vy_w, -s * vx_w + c * vy_w
    theta_x_dot, theta_y_dot = vx / r, vy / r
    p_body = x[index.body_q + 4:index.body_q + 7]
    height = float(p_body[2] - r)
    offset = math.sqrt((p_body[0] - px_w) ** 2 + (p_body[1] - py_w) ** 2
                       + (p_body[2] - pz_ball) ** 2)
    beta = math.acos(max(-1.0, min(1.0, bz)))
    return {
        "planar_state": np.array([
            theta_x, tilt_x - theta_x, theta_x_dot, rate_x - theta_x_dot,
            theta_y, tilt_y - theta_y, theta_y_dot, rate_y - theta_y_dot,
        ]),
        "tilt": np.array([tilt_x, tilt_y, beta]),
        "observation": np.array([tilt_x, tilt_y, rate_x, rate_y, height, vx, vy]),
        "ball_offset": np.array([offset]),
        "height": np.array([height]),
        "yaw": yaw,
    }


class Estimator(LeafSystem):
    """Input "plant_state"; outputs as described in the module docstring."""

    def __init__(self, plant, ball, body, ball_radius: float):
        super().__init__()
        self._index = StateIndex(plant, ball, body)
        self._radius = ball_radius
        self._state = self.DeclareVectorInputPort("plant_state", self._index.size)
        # One estimate per plant state, shared by all output ports.
        self._cache = self.DeclareCacheEntry(
            "estimate",
            ValueProducer(allocate=lambda: AbstractValue.Make({}), calc=self._calc),
            {self._state.ticket()},
        )
        sizes = {"planar_state": 8, "tilt": 3, "observation": len(OBSERVATION_NAMES),
                 "ball_offset": 1, "height": 1}
        for name, size in sizes.items():
            self.DeclareVectorOutputPort(
                name, BasicVector(size), self._make_output(name),
                prerequisites_of_calc={self._cache.ticket()},
            )

    def _calc(self, context, value):
        value.set_value(estimate(self._index, self._state.Eval(context), self._radius))

    def _make_output(self, name):
        def output(context, out):
            out.SetFromVector(self._cache.Eval(context)[name])

        return output

    @property
    def index(self) -> StateIndex:
        return self._index
