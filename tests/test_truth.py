"""The robot apart from its model (config.truth): model error, sensor noise,
loop delay and pushes, and ``ballbot robustness``."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ballbot_drake.control import design_lqr
from ballbot_drake.params import load_config, truth_config
from ballbot_drake.recovery import EpisodeRunner


def test_changing_only_the_robot_keeps_the_controller():
    nominal = load_config()
    heavy = load_config()
    heavy.truth.body_mass = 1.3
    heavy.truth.com_height = 1.2
    np.testing.assert_array_equal(design_lqr(heavy).K, design_lqr(nominal).K)
    masses = []
    for cfg in (nominal, heavy):
        plant = EpisodeRunner(cfg, "lqr", log=False).plant
        masses.append(plant.CalcTotalMass(plant.CreateDefaultContext()))
    assert masses[1] - masses[0] == pytest.approx(0.3 * nominal.robot.mass_above_ball, rel=1e-6)
    assert truth_config(nominal) is nominal  # nothing perturbed: the same object


def _noisy_run(seed):
    cfg = load_config()
    cfg.truth.tilt_noise_deg = 0.3
    cfg.truth.wheel_speed_noise = 0.5
    cfg.truth.noise_seed = seed
    return EpisodeRunner(cfg, "lqr").run(30.0, 4.0, 0.6).trajectory


def test_noise_is_reproducible_from_its_seed():
    a, b, c = _noisy_run(1), _noisy_run(1), _noisy_run(2)
    np.testing.assert_array_equal(a.motor_torque, b.motor_torque)
    assert np.abs(a.motor_torque - c.motor_torque).max() > 1e-3


def test_noise_is_reproducible_from_one_episode_to_the_next():
    cfg = load_config()
    cfg.truth.tilt_noise_deg = 0.3
    runner = EpisodeRunner(cfg, "lqr")
    first = runner.run(30.0, 4.0, 0.4).trajectory
    second = runner.run(30.0, 4.0, 0.4).trajectory
    np.testing.assert_array_equal(first.motor_torque, second.motor_torque)


def test_a_push_moves_the_body():
    cfg = load_config()
    cfg.truth.push_impulse = 3.0
    cfg.truth.push_time_s = 0.2
    cfg.truth.push_direction_deg = 60.0
    result = EpisodeRunner(cfg, "lqr").run(0.0, 0.0, 1.0)
    traj = result.trajectory
    before = traj.time < 0.2
    assert np.degrees(traj.beta[before]).max() < 0.05
    assert result.max_tilt_deg > 1.0
    # Pushed toward 60 deg: during the push the body leans there, and the
    # robot rolls there (the LQR, braking it, then leans it back).
    k = int(np.searchsorted(traj.time, 0.215))
    assert np.degrees(traj.beta[k]) > 0.1
    assert np.degrees(np.arctan2(traj.tilt_y[k], traj.tilt_x[k])) == pytest.approx(60.0, abs=3)
    k = int(np.searchsorted(traj.time, 0.5))
    x, y = traj.ball_xy[:, k]
    assert np.hypot(x, y) > 0.05
    assert np.degrees(np.arctan2(y, x)) == pytest.approx(60.0, abs=10)


def test_the_delay_shifts_the_drives_targets():
    runs = {}
    for steps in (0, 5):
        cfg = load_config()
        cfg.truth.delay_steps = steps
        runs[steps] = EpisodeRunner(cfg, "lqr").run(210.0, 6.0, 0.3)
    late = runs[5].trajectory.motor_torque
    assert np.abs(late[:, 0]).max() < 1e-9  # nothing yet at t = 0 ...
    assert np.abs(runs[0].trajectory.motor_torque[:, 1]).max() > 0.1  # ... the prompt one acts


def _robustness(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "ballbot_drake", "robustness", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_robustness_rows(tmp_path):
    # Two workers, as on a 2-core machine: the default (one a core) would start
    # as many processes as a large CI machine has cores.
    proc = _robustness("--controller", "lqr", "--perturbation", "push", "--values", "0", "6",
                       "--out", str(tmp_path), "--json", "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    assert [r["value"] for r in rows] == [0.0, 6.0]
    for r in rows:
        assert {"perturbation", "value", "controller", "recovered_fraction"} <= set(r)
        assert r["perturbation"] == "push" and r["controller"] == "lqr"
    assert rows[0]["recovered_fraction"] == 1.0  # no push: it stays up
    assert rows[1]["recovered_fraction"] < 1.0  # 6 N s topples it in some direction
    assert (tmp_path / "robustness.png").stat().st_size > 5000
    assert "lqr,push,6," in (tmp_path / "robustness.csv").read_text()
    # The same folder with another configuration is refused, not mixed in.
    other = tmp_path / "other.yaml"
    other.write_text("controller:\n  residual_gate_deg: 3.0\n")
    proc = _robustness("--controller", "lqr", "--perturbation", "push", "--values", "0",
                       "--out", str(tmp_path), "--config", str(other))
    assert proc.returncode == 2
    assert "holds a different sweep" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def exit_code(args) -> int:
    from ballbot_drake.cli import main

    try:
        return main(args)
    except SystemExit as stop:  # argparse's own refusals
        return stop.code


@pytest.mark.parametrize("args, says", [
    (("--perturbation", "wind"), "unknown perturbation"),
    (("--perturbation", "tilt_noise", "--values", "-1"), "non-negative"),
    (("--perturbation", "delay", "--values", "0.003"), "whole number of plant steps"),
    (("--perturbation", "body_mass", "--values", "0"), "positive"),
    (("--perturbation", "body_mass", "current_limit", "--values", "1"), "exactly one"),
])
def test_robustness_bad_input_exits_2_one_line(tmp_path, args, says, capsys):
    """In this process (as tests/test_cli.py's bad input); as a process, the
    refusal of another folder's sweep in test_robustness_rows."""
    assert exit_code(["robustness", "--out", str(tmp_path), *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], lines
    assert not any(tmp_path.iterdir())  # refused before anything ran


def test_negative_noise_in_a_config_is_refused(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("truth:\n  tilt_noise_deg: -0.1\n")
    assert exit_code(["simulate", "--beta", "3", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert "truth.tilt_noise_deg" in err and len(err.strip().splitlines()) == 1
