"""The planar model, its linearisation and the LQR."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from ballbot_drake.control import design_lqr, virtual_gain_factor
from ballbot_drake.planar import (
    PlanarBallbot,
    PlanarParams,
    accelerations,
    analytic_linearization,
    planar_params,
)


@pytest.fixture(scope="module")
def design(config):
    return design_lqr(config)


def paper_accelerations(p: PlanarParams, q, v, tau):
    """The paper's closed form q'' = [(b F' - a G2)/c, (a F' - b G')/c]."""
    theta, phi = q
    td, pd = v
    s, co = np.sin(theta + phi), np.cos(theta + phi)
    mB, rb, l, g = p.m_body, p.r_ball, p.l, p.g
    a = mB * g * l * s - p.mu_theta * td + l * mB * rb * s * (pd + td) ** 2
    b = tau - p.mu_phi * pd + g * l * mB * s
    c = p.gamma2**2 - p.gamma1 * p.gamma2 + l**2 * mB**2 * rb**2 * co**2
    theta_dd = (b * (p.gamma2 + l * mB * rb * co) - a * p.gamma2) / c
    phi_dd = (a * (p.gamma2 + l * mB * rb * co) - b * (p.gamma1 + 2 * l * mB * rb * co)) / c
    return theta_dd, phi_dd


def test_dynamics_match_the_papers_closed_form(config):
    p = planar_params(config)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, v, tau = rng.normal(size=2), rng.normal(size=2), rng.normal()
        np.testing.assert_allclose(accelerations(p, q, v, tau),
                                   paper_accelerations(p, q, v, tau), rtol=1e-10)


def test_drake_linearisation_equals_the_analytic_model(design):
    A, B = analytic_linearization(design.params)
    np.testing.assert_allclose(design.A_torque, A, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(design.B_torque, B, rtol=1e-9, atol=1e-9)


def test_design_model_is_the_torque_model_closed_with_the_speed_loop(config, design):
    # tau = -(R/r_w) k_v (u + (R/r_w) phi'): B_u = -(R/r_w) k_v B_tau and the
    # phi' column gains -(R/r_w)^2 k_v B_tau.
    ratio = config.robot.ball_radius / config.robot.wheel_radius
    k_v = config.motor.speed_gain * virtual_gain_factor(config.robot)[0]
    assert design.k_v == pytest.approx(k_v)
    A_expected = design.A_torque.copy()
    A_expected[:, 3] += (-(ratio**2) * k_v * design.B_torque).ravel()
    np.testing.assert_allclose(design.A, A_expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(design.B, -ratio * k_v * design.B_torque, rtol=1e-9)


def test_lqr_gain_agrees_with_python_control(design):
    import control as ct  # 2.7 s to import (scipy.signal, pyplot): here, not at collection

    K, _, _ = ct.lqr(design.A, design.B, design.Q, design.R)
    np.testing.assert_allclose(design.K, K, rtol=1e-6)
    assert np.all(design.closed_loop_eigenvalues.real < 0)
    # The open loop is unstable (an inverted pendulum).
    assert np.max(np.linalg.eigvals(design.A).real) > 1.0


def test_frictionless_planar_model_conserves_energy(config):
    import dataclasses

    p = dataclasses.replace(planar_params(config), mu_theta=0.0, mu_phi=0.0)
    builder = DiagramBuilder()
    plant = builder.AddSystem(PlanarBallbot(p))
    zero = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(zero.get_output_port(), plant.get_input_port(0))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-9)
    context = simulator.get_mutable_context()
    x0 = np.array([0.0, 0.3, 0.0, 0.0])  # tilted 0.3 rad, released
    context.SetContinuousState(x0)

    def energy(x):
        theta, phi, td, pd = x
        w = td + pd
        kin = 0.5 * (p.I_ball + p.m_ball * p.r_ball**2) * td**2 + 0.5 * p.m_body * (
            p.r_ball**2 * td**2 + 2 * p.r_ball * p.l * td * w * np.cos(theta + phi)
            + p.l**2 * w**2) + 0.5 * p.I_body * w**2
        return kin + p.m_body * p.g * p.l * np.cos(theta + phi)

    e0 = energy(x0)
    simulator.AdvanceTo(1.0)  # falls through ~90 degrees
    x1 = context.get_continuous_state_vector().CopyToVector()
    assert abs(x1[0] + x1[1]) > 1.0  # it really moved
    assert energy(x1) == pytest.approx(e0, rel=1e-6)
