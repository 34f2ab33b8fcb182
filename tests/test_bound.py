"""The physical limit of recovery (ballbot_drake/bound.py, ``ballbot bound``)."""

import copy
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from ballbot_drake.bound import WheelLoads, check_recovery, symmetric_alpha
from ballbot_drake.control.kinematics import omni_jacobian


def test_wheel_loads_at_rest_carry_the_body(config):
    loads = WheelLoads(config, 30.0)
    N, F, torque, omega, (floor_h, floor_v) = loads.forces(np.zeros(4), 0.0)
    zenith = math.radians(config.robot.wheel_zenith_deg)
    np.testing.assert_allclose(N, loads.p.m_body * loads.p.g / (3 * math.cos(zenith)))
    np.testing.assert_allclose(F, 0.0, atol=1e-12)
    assert floor_h == pytest.approx(0.0, abs=1e-9)
    assert floor_v == pytest.approx((loads.p.m_body + loads.p.m_ball) * loads.p.g)


@pytest.mark.parametrize("alpha", [0.0, 37.0, 90.0, 250.0])
def test_wheel_loads_agree_with_the_drives_kinematics(config, alpha):
    """The drive forces, derived here from the contact geometry, give the
    virtual-wheel torque the LQR's design model uses (J^T tau_motor =
    -tau / (R / r_w) along alpha), and the wheel speeds are J's."""
    loads = WheelLoads(config, alpha)
    J = omni_jacobian(config.robot)
    ratio = config.robot.ball_radius / config.robot.wheel_radius
    h = np.array([math.cos(math.radians(alpha)), math.sin(math.radians(alpha)), 0.0])
    _, _, torque, omega, _ = loads.forces(np.array([0.0, 0.0, 0.0, 1.0]), 1.0, qdd=(0.0, 0.0))
    np.testing.assert_allclose(J.T @ np.array(torque), -h / ratio, atol=1e-12)
    np.testing.assert_allclose(omega, J @ (-ratio * h), atol=1e-12)


def test_a_hard_push_unloads_a_wheel(config):
    """Leaning hard with a large torque lifts the wheel on one side: the
    normal-force row, which the bound keeps >= 0, goes negative."""
    loads = WheelLoads(config, 90.0)  # toward the wheel at 90
    N, *_ = loads.forces(np.array([0.0, math.radians(20.0), 0.0, 0.0]), 25.0)
    assert min(N) < 0.0 < max(N)


def test_symmetric_directions(config):
    # wheels at 90, 210, 330: the fundamental directions are [90, 150]
    assert symmetric_alpha(config, 90.0) == 90.0
    assert symmetric_alpha(config, 210.0) == 90.0
    assert symmetric_alpha(config, 0.0) == 120.0
    assert symmetric_alpha(config, 60.0) == 120.0
    assert symmetric_alpha(config, 270.0) == 150.0


def test_bound_program_feasible_small_infeasible_far_beyond(config):
    small = check_recovery(config, 90.0, 3.0)
    assert small.feasible, small.status
    # It ends upright at rest, and its loads meet every row.
    assert abs(small.state[0, -1] + small.state[1, -1]) < 1e-6
    loads = WheelLoads(config, 90.0)
    for k in range(small.state.shape[1]):
        assert min(loads.rows(small.state[:, k], small.torque[k])) > -1e-5
    far = check_recovery(config, 90.0, 35.0)
    assert not far.feasible


def test_a_recovery_from_14_degrees_toward_a_wheel_is_found(config):
    """The LQR and the MPC recover 13 deg toward a wheel: the bound finds a
    recovery from above it (14 deg), within every load row."""
    r = check_recovery(config, 90.0, 14.0)
    assert r.feasible, r.status
    assert abs(r.state[0, -1] + r.state[1, -1]) < 1e-6
    loads = WheelLoads(config, 90.0)
    for k in range(r.state.shape[1]):
        assert min(loads.rows(r.state[:, k], r.torque[k])) > -1e-5


def _bound_cli(*args):
    return subprocess.run([sys.executable, "-m", "ballbot_drake", "bound", *args],
                          capture_output=True, text=True, timeout=300)


def test_bound_cli_json_line():
    """The command's one JSON line and exit status.  What the scan finds at
    the default knots is test_a_recovery_from_14_degrees...'s; here one solve
    (2 deg on 11 knots: the scan's first step, and --beta-max 3 with
    --tolerance 1 leaves nothing to refine) keeps the command quick."""
    proc = _bound_cli("--alpha", "90", "--json", "--knots", "11", "--tolerance", "1",
                      "--beta-max", "3", "--no-knot-refinement")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    row = json.loads(lines[0])
    assert {"alpha_deg", "beta_bound_deg", "beta_infeasible_deg", "solver", "checks"} <= set(row)
    assert row["solver"] == "snopt" and row["alpha_deg"] == 90.0
    assert row["beta_bound_deg"] == 2.0 and row["checks"] == 1 and row["knots"] == 11
    assert row["yaw_torque_max"] == 0.0 and row["failed_below_deg"] == []


def exit_code(args) -> int:
    from ballbot_drake.cli import main

    try:
        return main(args)
    except SystemExit as stop:  # argparse's own refusals
        return stop.code


@pytest.mark.parametrize("args, says", [
    (("--alpha", "0", "--solver", "mosek"), "invalid choice"),
    (("--alpha", "0", "--knots", "1"), "--knots"),
    (("--alpha-step", "7", "--out", "x"), "divide 360"),
    (("--alpha-step", "30"), "--out"),
    (("--alpha", "0", "--alpha-step", "30"), "not allowed"),
    (("--alpha", "0", "--replay-yaw"), "--replay-yaw goes with --replay"),
    (("--alpha", "0", "--yaw-torque-max", "-1"), "--yaw-torque-max"),
    (("--alpha", "0", "--beta-start", "40"), "--beta-start"),
])
def test_bound_bad_settings_exit_2_one_line(args, says, capsys):
    """In this process (as tests/test_cli.py's bad input); the process's own
    exit status is test_bound_cli_refuses_as_a_process's."""
    assert exit_code(["bound", *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], lines


def test_bound_cli_refuses_as_a_process():
    proc = _bound_cli("--alpha", "0", "--knots", "1")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--knots" in lines[0], proc.stderr


def test_replay_with_yaw_gives_the_plans_torque_about_the_body_axis(config):
    """A plan that stays upright and asks for 0.5 N m about the body's axis:
    replayed with ``yaw`` the three drives give the motor torques the bound's
    wheel loads assign to it (within the speed loop's lag), and the ball
    turns against the body the right way; without it, none."""
    from ballbot_drake.bound import BoundResult, replay
    from ballbot_drake.control.kinematics import virtual_from_motor

    t = np.linspace(0.0, 1.0, 11)
    plan = BoundResult(90.0, 0.0, True, "test", "test", 0.0, time=t, state=np.zeros((4, 11)),
                       torque=np.zeros(11), yaw_torque=np.full(11, 0.5))
    expected = 0.5 * config.robot.wheel_radius * WheelLoads(config, 90.0).F_per_yaw
    for yaw in (False, True):
        episode = replay(config, 90.0, plan, beta_deg=0.0, duration_s=0.8, yaw=yaw)
        assert episode.recovered
        traj = episode.trajectory
        mid = np.searchsorted(traj.time, 0.5)
        torque = traj.motor_torque[:, mid]
        spin = (virtual_from_motor(config.robot) @ traj.motor_speed)[2, mid]
        if yaw:
            np.testing.assert_allclose(torque, expected, rtol=0.15)
            assert np.sign(spin) == np.sign(0.5) and abs(spin) > 1.0
        else:
            np.testing.assert_allclose(torque, 0.0, atol=1e-3)
            assert abs(spin) < 1e-3


def test_symmetric_directions_agree_near_the_edge(config):
    """120 and 0 deg are one direction under the robot's 120-degree turn: the
    same program up to the order of the wheels' rows.  Both are feasible just
    below the bound between the wheels (15.5 deg at 31 knots, docs/results.md)
    and infeasible just above it, and their plans agree."""
    from dataclasses import replace

    from ballbot_drake.bound import BoundSettings, robust_check

    settings = BoundSettings(solver="ipopt")
    below = [robust_check(config, a, 15.25, settings) for a in (120.0, 0.0)]
    assert all(r.feasible for r in below), [r.status for r in below]
    np.testing.assert_allclose(below[0].torque, below[1].torque, atol=1e-3 * np.max(
        np.abs(below[0].torque)))
    single = replace(settings, solver="snopt", multistart=False)
    above = [check_recovery(config, a, 16.25, single) for a in (120.0, 0.0)]
    assert not any(r.feasible for r in above), [r.status for r in above]


def test_a_torque_about_the_tilted_axis_tips_the_body_out_of_the_plane(config):
    """The cause of the falls between the wheels (docs/results.md): a plan that
    adds a torque about the body's axis (as the bound once allowed), its motor
    torques applied open loop, tips the 3-D body out of the plane within
    0.2 s; a plan without it (the bound now) stays in the plane, follows its
    planned tilt, and tracked with the LQR it recovers from 1 deg below the
    bound (14.5 deg at 120)."""
    from ballbot_drake.bound import BoundSettings, open_loop, replay

    a = 120.0
    with_axis = check_recovery(config, a, 17.5, BoundSettings(solver="ipopt",
                                                              yaw_torque_max=50.0))
    plain = check_recovery(config, a, 14.5, BoundSettings(solver="ipopt"))
    assert with_axis.feasible and plain.feasible
    assert np.max(np.abs(with_axis.yaw_torque)) > 0.5

    def out_of_plane_deg(plan, t=0.2):
        tr = open_loop(config, a, plan, duration_s=t).trajectory
        r = math.radians(a)
        perp = -tr.tilt_x[-1] * math.sin(r) + tr.tilt_y[-1] * math.cos(r)
        inplane = tr.tilt_x[-1] * math.cos(r) + tr.tilt_y[-1] * math.sin(r)
        planned = np.interp(tr.time[-1], plan.time, plan.state[0] + plan.state[1])
        return math.degrees(abs(perp)), math.degrees(abs(inplane - planned))

    assert out_of_plane_deg(with_axis)[0] > 2.0
    perp, lag = out_of_plane_deg(plain)
    assert perp < 0.3 and lag < 0.6
    assert replay(config, a, plain).recovered


def test_the_bound_is_the_same_for_a_config_that_keeps_the_planar_model(config):
    """The bound reads the planar model and the drives' and contacts'
    limits, nothing of the 3-D simulation: a finer plant step, another ball
    mesh or other contact damping leave the optimised motion as it was, to
    the bit; a change to the planar model (the body's mass) moves it."""
    from ballbot_drake.bound import BoundSettings

    s = BoundSettings(knots=11, multistart=False)
    base = check_recovery(config, 120.0, 8.0, s)
    other = copy.deepcopy(config)
    other.contact.time_step = 0.0005
    other.contact.ball_mesh = "icosphere"
    other.contact.hunt_crossley_dissipation *= 2
    same = check_recovery(other, 120.0, 8.0, s)
    assert base.feasible and same.feasible
    np.testing.assert_array_equal(base.state, same.state)
    np.testing.assert_array_equal(base.torque, same.torque)
    heavier = copy.deepcopy(config)
    heavier.robot.mass_above_ball *= 1.1
    moved = check_recovery(heavier, 120.0, 8.0, s)
    assert moved.feasible and not np.array_equal(moved.torque, base.torque)
