"""The constrained MPC (control/mpc.py): limits, recoveries, determinism, errors."""

import math
import subprocess
import sys

import numpy as np
import pytest

from ballbot_drake.control.motors import torque_bounds
from ballbot_drake.control.mpc import MpcProblem
from ballbot_drake.params import load_config


def _commanded_torques_within(problem, motor):
    """Worst excess (N m) of the drives' desired torques over their band and
    current limit, over every command of the last episode whose band at the
    measured speeds is not empty."""
    worst, checked = -np.inf, 0
    for w, u in problem.commands:
        lower, upper = torque_bounds(motor, w)
        if np.any(lower > upper):
            continue
        tau = problem.torques(u, w)
        worst = max(worst, float(np.max(tau - upper)), float(np.max(lower - tau)))
        checked += 1
    return worst, checked


def test_mpc_never_commands_beyond_the_drives_limits(runner, config):
    """At the edge (alpha 0: the LQR falls from 11 deg, the MPC recovers
    from 12 and falls from 13), every command keeps the drives inside their
    limits."""
    mpc_runner = runner("mpc")
    problem = mpc_runner.handles.mpc_system.problem
    active = 0
    for beta in (11.0, 13.0):
        mpc_runner.run(0.0, beta, 2.0)
        worst, checked = _commanded_torques_within(problem, config.motor)
        assert checked > 50
        assert worst <= 0.0, f"beta {beta}: a command exceeds the limits by {worst:.2e} N m"
        active += len(problem.commands) - problem.unconstrained
    assert active > 20  # the limits were active, so the check means something


def test_mpc_plan_meets_the_limits_at_random_states(config):
    problem = MpcProblem(config)
    rng = np.random.default_rng(0)
    for _ in range(40):
        x = np.zeros(8)
        x[[1, 5]] = np.radians(rng.uniform(-14, 14, 2))
        x[[3, 7]] = rng.uniform(-1.5, 1.5, 2)
        x[[2, 6]] = rng.uniform(-3, 3, 2)
        w = problem.W @ x + rng.normal(0, 0.5, 3)
        u, ok = problem.solve(x, w)
        lower, upper = torque_bounds(config.motor, w)
        tau = problem.torques(u, w)
        assert ok
        assert np.all(tau <= upper + 1e-12) and np.all(tau >= lower - 1e-12)


def test_mpc_is_close_to_the_lqr_near_upright(config):
    """No limit active: the discrete LQR of the same weights (10 % softer than
    the continuous gain at 0.02 s), and no solver call."""
    problem = MpcProblem(config)
    x = np.zeros(8)
    x[1], x[3], x[5] = math.radians(0.3), 0.05, math.radians(-0.2)
    u, ok = problem.solve(x, problem.W @ x)
    lqr = np.array([-problem.K @ x[:4], -problem.K @ x[4:]])
    assert ok and problem.unconstrained == 1
    np.testing.assert_allclose(u, lqr, rtol=0.2)
    assert np.all(np.sign(u) == np.sign(lqr))


def test_mpc_recovers_small_tilts_in_12_directions(runner):
    mpc_runner = runner("mpc")
    for alpha in range(0, 360, 30):
        result = mpc_runner.run(float(alpha), 5.0, 2.5)
        assert result.recovered, f"alpha {alpha}: {result.summary()}"
        assert result.final_tilt_deg < 0.5


def test_mpc_same_tilt_twice_same_trajectory(runner):
    mpc_runner = runner("mpc")
    first = mpc_runner.run(150.0, 11.0, 1.5)
    mpc_runner.run(20.0, 6.0, 0.5)  # something else in between
    second = mpc_runner.run(150.0, 11.0, 1.5)
    a, b = first.trajectory, second.trajectory
    np.testing.assert_array_equal(a.tilt_x, b.tilt_x)
    np.testing.assert_array_equal(a.motor_torque, b.motor_torque)
    assert first.controller_stats["solves"] == second.controller_stats["solves"] == 150


def test_mpc_recovers_where_the_lqr_falls(runner):
    """The reason to have it: at alpha 0 the LQR falls from 11 deg, the MPC
    (which plans within the current limit instead of being clipped by it)
    recovers (from up to 12 deg on the report grid)."""
    assert not runner("lqr").run(0.0, 11.0, 3.0).recovered
    assert runner("mpc").run(0.0, 11.0, 3.0).recovered


@pytest.mark.parametrize("setting, field", [
    ("solver: gurobi", "mpc.solver"),
    ("horizon_steps: 0", "mpc.horizon_steps"),
    ("limit_margin: 0.0", "mpc.limit_margin"),
    ("step_s: -0.01", "mpc.step_s"),
])
def test_bad_mpc_settings_exit_2_with_one_line(tmp_path, setting, field, capsys):
    """In this process (as tests/test_cli.py's bad input); the first case also
    as a process."""
    from ballbot_drake.cli import main

    path = tmp_path / "bad.yaml"
    path.write_text(f"mpc:\n  {setting}\n")
    args = ["simulate", "--controller", "mpc", "--beta", "3", "--duration", "0.1",
            "--config", str(path)]
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], lines
    if setting == "solver: gurobi":
        proc = subprocess.run([sys.executable, "-m", "ballbot_drake", *args],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and field in lines[0], proc.stderr


def test_an_mpc_that_cannot_act_is_refused():
    """A drive with no current to give leaves the MPC no command: refused at
    load time (motor.current_limit must be positive)."""
    config = load_config()
    config.motor.current_limit = 0.0
    from ballbot_drake.params import ConfigError, validate

    with pytest.raises(ConfigError, match="current_limit"):
        validate(config)
