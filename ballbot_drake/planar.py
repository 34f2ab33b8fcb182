"""The paper's planar ballbot model (its section IV-B) as a Drake LeafSystem.

Generalised coordinates q = [theta, phi]: theta is the ball's rotation (the
ball centre is at x = r_b * theta), phi the body's rotation relative to the
ball, so the body's tilt from vertical is theta + phi.  The input tau is the
torque on phi (ball-body).  Equations of motion, as printed in the paper:

    M(q) q'' + C(q, q') + G(q) + D(q') = [0, tau]

    M = [[G1 + 2 mB rb l cos(theta+phi), G2 + mB rb l cos(theta+phi)],
         [G2 + mB rb l cos(theta+phi),   G2                         ]]
    C = [-mB rb l sin(theta+phi) (theta' + phi')^2, 0]
    G = [-mB g l sin(theta+phi), -mB g l sin(theta+phi)]
    D = [mu_theta theta', mu_phi phi']
    G1 = Ib + IB + mb rb^2 + mB rb^2 + mB l^2,   G2 = IB + mB l^2

We checked M, C and G against the Lagrangian the paper gives (they are
right).  The system is AutoDiff-able (``PlanarBallbot_[T]``) so that Drake's
``Linearize`` can differentiate it.
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, cos, sin
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .model import inertial_plant
from .params import Config, dump_config

GRAVITY = 9.81


@dataclass(frozen=True)
class PlanarParams:
    m_ball: float  # kg
    r_ball: float  # m
    I_ball: float  # kg m^2 about the ball centre
    m_body: float  # kg, everything above the ball (the paper's m_B)
    l: float  # m, its centre of mass above the ball centre
    # kg m^2: its inertia about its own centre of mass (the paper calls I_B
    # the inertia "with respect to the center of the ball", yet its kinetic
    # energy adds m_B l^2 to I_B, which is only right about the COM).
    I_body: float
    mu_theta: float  # N m s/rad, ball-floor viscous friction
    mu_phi: float  # N m s/rad, ball-body viscous friction
    g: float = GRAVITY

    @property
    def gamma1(self) -> float:
        return (self.I_ball + self.I_body + self.m_ball * self.r_ball**2
                + self.m_body * self.r_ball**2 + self.m_body * self.l**2)

    @property
    def gamma2(self) -> float:
        return self.I_body + self.m_body * self.l**2


def planar_params(config: Config) -> PlanarParams:
    """The planar model's parameters, taken from the 3-D robot.

    The body's inertia is the composite inertia of everything above the ball
    (body, hubs, rollers) about its centre of mass, computed by Drake from
    the same SDF the simulation uses, so the two models cannot drift apart.
    """
    return _planar_params_cached(dump_config(config))


@lru_cache(maxsize=16)
def _planar_params_cached(config_yaml: str) -> PlanarParams:
    config = yaml_load_typed(schema=Config, data=config_yaml)
    plant, _, body = inertial_plant(config)
    context = plant.CreateDefaultContext()
    above = [
        plant.get_body(i)
        for i in plant.GetBodyIndices(body.model_instance())
        if plant.get_body(i).name() != "ball"
    ]
    # Upright: body frame = world frame, origin at the ball centre.
    plant.SetFreeBodyPose(context, body, RigidTransform())
    M_BBo_B = plant.CalcSpatialInertia(
        context, body.body_frame(), [b.index() for b in above]
    )
    mass = M_BBo_B.get_mass()
    com = M_BBo_B.get_com()
    I_Bcm = M_BBo_B.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    robot = config.robot
    return PlanarParams(
        m_ball=robot.ball_mass,
        r_ball=robot.ball_radius,
        I_ball=robot.ball_inertia,
        m_body=mass,
        l=float(com[2]),
        # The x and y axes differ by the rollers' positions (< 0.1 %).
        I_body=float(0.5 * (I_Bcm[0, 0] + I_Bcm[1, 1])),
        mu_theta=config.controller.mu_theta,
        mu_phi=config.controller.mu_phi,
    )


def accelerations(p: PlanarParams, q, v, tau):
    """q'' of the planar model; works for float, AutoDiffXd and Expression."""
    theta, phi = q
    theta_dot, phi_dot = v
    c = cos(theta + phi)
    s = sin(theta + phi)
    k = p.m_body * p.r_ball * p.l
    m00 = p.gamma1 + 2 * k * c
    m01 = p.gamma2 + k * c
    m11 = p.gamma2
    # Right-hand side [0, tau] - C - G - D.
    w = theta_dot + phi_dot
    gravity = p.m_body * p.g * p.l * s
    f0 = k * s * w * w + gravity - p.mu_theta * theta_dot
    f1 = tau + gravity - p.mu_phi * phi_dot
    det = m00 * m11 - m01 * m01
    theta_ddot = (m11 * f0 - m01 * f1) / det
    phi_ddot = (m00 * f1 - m01 * f0) / det
    return theta_ddot, phi_ddot


@TemplateSystem.define("PlanarBallbot_")
def PlanarBallbot_(T):
    class Impl(LeafSystem_[T]):
        """Input "torque" (tau on phi); output "state" [theta, phi, theta', phi']."""

        def _construct(self, params: PlanarParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = params
            self.DeclareContinuousState(2, 2, 0)
            self.DeclareVectorInputPort("torque", BasicVector_[T](1))
            self.DeclareVectorOutputPort(
                "state", BasicVector_[T](4), self._copy_state,
                prerequisites_of_calc={self.all_state_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            tau = self.get_input_port(0).Eval(context)[0]
            theta_ddot, phi_ddot = accelerations(self.params, x[:2], x[2:], tau)
            derivatives.get_mutable_vector().SetFromVector(
                np.array([x[2], x[3], theta_ddot, phi_ddot])
            )

        def _copy_state(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    return Impl


PlanarBallbot = PlanarBallbot_[None]


def analytic_linearization(p: PlanarParams) -> tuple[np.ndarray, np.ndarray]:
    """The paper's linear model x' = A x + B tau about the upright state.

    The printed A and B have two typos that we correct here:
    - G is printed as "Gamma + 2 m_B r_b l"; it is Gamma_1 + 2 m_B r_b l
      (the (1,1) entry of M at the upright state);
    - A[3, 2] is printed with the ball mass, -mu_theta (Gamma_2 + m_b r_b l)/H;
      it is the body mass: -mu_theta (Gamma_2 + m_B r_b l)/H = -mu_theta F/H.
    Everything else is as printed: F = Gamma_2 + m_B r_b l, and
    H = Gamma_2^2 - Gamma_1 Gamma_2 + m_B^2 l^2 r_b^2 (H < 0: minus det M).
    """
    mB, rb, l, g = p.m_body, p.r_ball, p.l, p.g
    G1, G2 = p.gamma1, p.gamma2
    F = G2 + mB * rb * l
    G = G1 + 2 * mB * rb * l
    H = G2**2 - G1 * G2 + mB**2 * l**2 * rb**2
    a = mB**2 * l**2 * g * rb / H
    b = mB * g * l * (F - G) / H
    A = np.array([
        [0, 0, 1, 0],
        [0, 0, 0, 1],
        [a, a, p.mu_theta * G2 / H, -p.mu_phi * F / H],
        [b, b, -p.mu_theta * F / H, p.mu_phi * G / H],
    ])
    B = np.array([[0], [0], [F / H], [-G / H]])
    return A, B
