"""The "library" controller (controllers/library.py): plans of the bound's
trajectory optimisation tracked by TVLQR, chosen from the estimated state.

A tiny plan file ships with the tests (tests/fixtures/library_tiny.npz: two
plans toward alpha 120, from 11 and 13 deg at rest, with 0.9 of the current
limit; made by ``plan_library.build_and_save`` in about 30 s)."""

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballbot_drake.controllers.library import (
    Library,
    LibraryController,
    LibraryFileError,
    LibraryPolicy,
    load_library,
)
from ballbot_drake.recovery import EpisodeRunner

TINY = Path(__file__).parent / "fixtures" / "library_tiny.npz"


@pytest.fixture(scope="module")
def tiny(config):
    return load_library(TINY, config)


@pytest.fixture(scope="module")
def policy(config, tiny):
    return LibraryPolicy(config, tiny)


def planar(alpha_deg, x4):
    """The 8-vector planar state of an in-plane state x4 toward alpha."""
    a = math.radians(alpha_deg)
    x4 = np.asarray(x4, float)
    return np.concatenate([math.cos(a) * x4, math.sin(a) * x4])


def at_rest(alpha_deg, beta_deg):
    return planar(alpha_deg, [0.0, math.radians(beta_deg), 0.0, 0.0])


def test_the_library_unfolds_over_the_symmetry(policy, tiny):
    assert [p.beta_deg for p in tiny.plans] == [11.0, 13.0]
    # alpha 120 lies off the mirror lines: six images per plan
    assert len(policy.images) == 12
    assert sorted({a for a, _ in policy.images}) == [0.0, 60.0, 120.0, 180.0, 240.0, 300.0]


def test_the_choice_follows_the_state_not_the_labels(policy, tiny):
    # At rest at 13 deg toward 120: the 13-deg plan from its start.
    c = policy.choose(at_rest(120, 13))
    assert policy.images[c.image] == (120.0, 1) and c.point == 0
    # At rest toward an image direction: that image.
    c = policy.choose(at_rest(240, 13))
    assert policy.images[c.image] == (240.0, 1)
    # The same tilt, 11 deg toward 120, but moving as the 13-deg plan does
    # where it passes 11 deg: that plan, then, not the 11-deg one from rest.
    plan = tiny.plans[1]
    tilt = np.degrees(plan.x_ref[:, 0] + plan.x_ref[:, 1])
    j = int(np.argmax(tilt < 11.0)) // 2 * 2  # a point the choice samples (every 2nd)
    moving = planar(120, plan.x_ref[j] + 0.3 * np.array([1.0, -1.0, 0, 0]))  # ball elsewhere
    c_rest, c_moving = policy.choose(at_rest(120, 11)), policy.choose(moving)
    assert policy.images[c_rest.image] == (120.0, 0) and c_rest.point == 0
    assert policy.images[c_moving.image] == (120.0, 1)
    assert c_moving.point == j
    # The ball's position does not count: the anchor takes it.
    assert c_moving.offset == pytest.approx(0.3, abs=1e-6)
    assert c_moving.value < 1e-6


def test_a_state_jump_switches_the_plan(config, policy):
    system = LibraryController(config, policy)
    mem = np.array([-1.0, 0, 0, 0, 0, 0, 0])  # LibraryController's initial memory
    u, mem = system.step(0.0, at_rest(120, 13), mem)
    assert policy.images[int(mem[0])] == (120.0, 1) and system.switches == 1
    # A state the plan's neighbourhood holds: kept, its time advancing.
    u, mem2 = system.step(0.01, at_rest(120, 13), mem)
    assert mem2[0] == mem[0] and system.switches == 1
    # Pushed over toward 300 (the opposite side), the body swinging that way:
    # another image.
    jump = planar(300, [0.0, math.radians(11), 0.0, 0.0])
    u, mem3 = system.step(0.02, jump, mem2)
    assert policy.images[int(mem3[0])][0] == 300.0 and system.switches == 2
    # Near upright: the plain LQR (mode -1) about where the ball is.
    still = planar(120, [2.0, -2.0 + math.radians(1), 0.0, 0.0])  # 1 deg, at rest
    u, mem4 = system.step(0.03, still, mem3)
    along = mem4[4:6] @ [math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)]
    assert mem4[0] == -1 and along == pytest.approx(2.0, abs=0.15)


@pytest.fixture(scope="module")
def runner(config, tiny):
    return EpisodeRunner(config, Library(library=tiny))


def test_a_tilt_between_two_plans_recovers_within_the_drives_limits(config, runner):
    """12 deg toward 120 (the plans: 11 and 13), where the LQR falls."""
    result = runner.run(120.0, 12.0, 3.0)
    assert result.recovered and not result.fell, result.summary()
    traj = result.trajectory
    motor = config.motor
    assert np.abs(traj.motor_torque).max() <= motor.current_torque_limit * (1 + 1e-9)
    assert np.abs(traj.motor_speed).max() < motor.no_load_speed
    assert result.controller_stats["updates"] == 300 and result.controller_stats["switches"] >= 1


def test_a_pushed_robot_switches_plan(config, tiny):
    cfg = copy.deepcopy(config)
    cfg.truth.push_impulse, cfg.truth.push_direction_deg = 10.0, 300.0
    cfg.truth.push_time_s = 0.3
    runner = EpisodeRunner(cfg, Library(library=tiny))
    system = runner.handles.controller_ports.systems["library"]
    system.keep_log = True
    result = runner.run(120.0, 12.0, 1.5)
    modes = [m for t, m, *_ in system.log if t < 0.3]
    after = [m for t, m, *_ in system.log if 0.3 < t < 0.4]
    assert len(set(modes)) == 1 and modes[0] >= 0
    assert any(m != modes[0] for m in after)
    assert not result.fell


def test_a_file_made_for_another_model_is_refused(config):
    other = copy.deepcopy(config)
    other.controller.r = 2.0
    with pytest.raises(LibraryFileError, match="another model"):
        load_library(TINY, other)


@pytest.mark.parametrize("kind", ["missing", "corrupt"])
def test_a_missing_or_corrupt_plan_file_is_one_line_and_exit_2(tmp_path, kind):
    path = tmp_path / "plans.npz"
    if kind == "corrupt":
        path.write_bytes(TINY.read_bytes()[:2000])
    proc = subprocess.run([sys.executable, "-m", "ballbot_drake", "library", "info", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "plan file" in lines[0], proc.stderr


def test_the_shipped_library_comes_to_rest_after_a_recovery(config, at_rest):
    """From 14 deg toward 250 (off the report grid) the shipped library
    recovers and from 10 s to 30 s rests like the LQR: tilt at most 0.3 deg,
    the ball at most 0.03 m/s in the world at the end.  (Its heading frame
    turns with the body, which spins slowly at rest, so the ball's speed is
    read from the plant, not from the planar state.)"""
    result_runner = EpisodeRunner(config, "library")
    result = result_runner.run(250.0, 14.0, 30.0)
    assert result.recovered, result.summary()
    at_rest(result_runner, result)


def test_compare_maps_the_library_beside_the_lqr(tmp_path):
    """`ballbot compare --also library`: its map, its comparison with the
    LQR and its figure, on a grid of two tilts."""
    from ballbot_drake.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--alpha-step", "180", "--beta-max", "8", "--beta-step", "8",
                 "--duration", "1.5", "--workers", "1", "--no-progress", "--also", "library",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "comparison.json").read_text())
    library = summary["library"]
    assert library["summary"]["controller"] == "library"
    assert library["summary"]["cells"] == 2
    assert set(library) == {"summary", "area_ratio", "only_library", "only_lqr"}
    assert (out / "library" / "summary.json").exists()
    assert (out / "comparison_library.png").stat().st_size > 10_000


def test_the_gym_env_learns_on_top_of_the_library_with_residual_base_library():
    """controller.residual_base: library puts the library controller under
    the residual: with a zero action the env recovers 15 deg toward 120 deg,
    where the LQR under it falls; an unknown base is refused."""
    from ballbot_drake.gym_env import BallbotRecoveryEnv
    from ballbot_drake.params import ConfigError, load_config, validate

    outcomes = {}
    for base in ("lqr", "library"):
        cfg = load_config()
        cfg.controller.residual_base = base
        env = BallbotRecoveryEnv(cfg)
        env.reset(seed=0, options={"alpha_deg": 120.0, "beta_deg": 15.0})
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(np.zeros(2))
            done = terminated or truncated
        outcomes[base] = info["recovered"]
    assert outcomes == {"lqr": False, "library": True}
    cfg = load_config()
    cfg.controller.residual_base = "mpc"
    with pytest.raises(ConfigError, match="residual_base"):
        validate(cfg)


def test_a_policy_trained_on_the_library_is_refused_on_the_lqr(tmp_path, random_policy):
    """The policy file records the base it was trained on; the compound
    controller refuses it on another base, with one sentence."""
    from ballbot_drake.diagram import build_diagram
    from ballbot_drake.gym_env import BallbotRecoveryEnv
    from ballbot_drake.params import load_config
    from ballbot_drake.policy import load_policy
    from ballbot_drake.policy_file import PolicyFileError

    cfg = load_config()
    cfg.controller.residual_base = "library"
    path = random_policy(tmp_path / "p.pt", BallbotRecoveryEnv(cfg))
    assert load_policy(path).residual_base == "library"
    build_diagram(cfg, "compound", policy=path)  # its own base: fine
    with pytest.raises(PolicyFileError, match="trained on top of the library"):
        build_diagram(load_config(), "compound", policy=path)
