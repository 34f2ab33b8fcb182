"""Closed-loop behaviour of the 3-D robot: falls, recoveries, agreement with
the planar model near upright, and time-step convergence."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from ballbot_drake.control import design_lqr
from ballbot_drake.recovery import EpisodeInputError, run_episode, tilt_rotation

SUMMARY_FIELDS = {"controller", "alpha_deg", "beta_deg", "duration_s", "recovered", "fell",
                  "max_tilt_deg", "final_tilt_deg", "wall_s", "real_time_factor"}


def test_tilt_convention():
    R = tilt_rotation(30.0, 10.0).matrix()
    a, b = math.radians(30), math.radians(10)
    np.testing.assert_allclose(R[:, 2], [math.sin(b) * math.cos(a), math.sin(b) * math.sin(a),
                                         math.cos(b)], atol=1e-12)


def test_run_episode_api(config):
    out = run_episode(config, "lqr", 210.0, 3.0, 1.0)
    assert SUMMARY_FIELDS <= set(out)
    assert out["controller"] == "lqr" and out["duration_s"] == 1.0
    assert out["real_time_factor"] > 0


def test_bad_episode_arguments(config):
    for args in [("lqr", 0, -1, 1), ("lqr", 0, float("nan"), 1), ("lqr", 0, 61, 1),
                 ("pid", 0, 3, 1), ("lqr", 0, 3, 0)]:
        with pytest.raises(EpisodeInputError):
            run_episode(config, *args)


def test_passive_robot_falls(runner):
    result = runner("passive").run(45.0, 3.0, 4.0)
    assert result.fell and not result.recovered


@pytest.mark.parametrize("alpha", range(0, 360, 30))
def test_lqr_recovers_from_3_degrees_in_every_direction(alpha, runner):
    result = runner("lqr").run(float(alpha), 3.0, 4.0)
    assert result.recovered, result.summary()
    assert result.final_tilt_deg < 0.5


def test_near_upright_the_3d_loop_follows_the_planar_linear_loop(config, runner):
    """From 1 degree, along each plane, over the first second.

    Tolerances: in the fast phase (0.15 s) the two agree to 0.05 deg.  After
    it the 3-D ball meets rolling resistance (its compliant contact patch,
    about 0.8 % of the load, measured in test_model) that the paper's viscous
    model lacks; to push the ball against it the body leans by
    mu_rr (m_b + m_B) R / (m_B l) = 0.2 deg, so over the whole second the
    tolerance is 0.2 deg plus 0.1 deg for the rollers' passing contact.
    """
    design = design_lqr(config)
    A_cl = design.A - design.B @ design.K
    lqr = runner("lqr")
    for alpha, plane in ((0.0, "x"), (90.0, "y")):
        result = lqr.run(alpha, 1.0, 1.0)
        traj = result.trajectory
        x0 = np.array([0.0, math.radians(1.0), 0.0, 0.0])
        planar = np.array([(expm(A_cl * t) @ x0)[:2].sum() for t in traj.time])
        ours = traj.tilt_x if plane == "x" else traj.tilt_y
        other = traj.tilt_y if plane == "x" else traj.tilt_x
        error = np.degrees(np.abs(ours - planar))
        fast = traj.time <= 0.15
        assert error[fast].max() < 0.05, error[fast].max()
        assert error.max() < 0.3, error.max()
        assert np.degrees(np.abs(other)).max() < 0.02  # the other plane stays still


@pytest.fixture(scope="module")
def reference_runner(runner, config):
    """The reference of docs/time_step.md: a plant step 4 times finer."""
    return runner("lqr", time_step=config.contact.time_step / 4)


# Cells at the recovery edge (docs/time_step.md): the LQR recovers from 10
# deg toward alpha 0, from 12 toward 30 and from 10 toward 75 (a direction
# between the 30-deg grid's), and falls from 12, 14 and 12 (toward 75 the
# ball is pushed out of the wheels).  With the contacts' old dissipation (2
# s/m) the edge toward 0 was 8 deg and toward 75 the 2 ms step "recovered"
# from 10 where 0.5 ms fell from 8.
EDGE_CELLS = ((0.0, 10.0), (0.0, 12.0), (30.0, 12.0), (30.0, 14.0), (75.0, 10.0), (75.0, 12.0))
# 5 s episodes; a recovery stops, recovered, once in the LQR's certified
# region of attraction (about 2 s here): its outcome is the full-length one's
# (ballbot_drake/settled.py; edge cells checked in tests/test_settled.py).
EDGE_EPISODE = {"duration_s": 5.0, "stop_when_settled": True}


@pytest.fixture(scope="module")
def edge_episode(runner):
    """edge_episode(alpha, beta): the summary of the default runner's
    EDGE_EPISODE, run once for the two edge tests below (the same episode: the
    runner is deterministic from one episode to the next, test_truth)."""
    done = {}

    def episode(alpha, beta):
        if (alpha, beta) not in done:
            done[(alpha, beta)] = runner("lqr").run(alpha, beta, **EDGE_EPISODE).summary()
        return done[(alpha, beta)]

    return episode


# The two tests share edge_episode's cells: under `pytest -n 2 --dist
# loadgroup` (make test) they run on the same worker.
@pytest.mark.xdist_group("recovery_edge")
def test_time_step_convergence_outcomes_at_the_edge(reference_runner, edge_episode):
    """At the edge the default step gives the outcomes of the 4x finer one."""
    refs = [reference_runner.run(alpha, beta, **EDGE_EPISODE) for alpha, beta in EDGE_CELLS]
    assert [ref.recovered for ref in refs] == [True, False] * 3
    for (alpha, beta), ref in zip(EDGE_CELLS, refs):
        ours = edge_episode(alpha, beta)
        assert ours["recovered"] == ref.recovered, (alpha, beta, ours, ref.summary())


@pytest.mark.xdist_group("recovery_edge")
def test_edges_agree_in_directions_120_degrees_apart(runner, edge_episode):
    """Three-fold symmetry at the edge: toward alpha, alpha + 120 and + 240
    the LQR recovers from the same tilts and falls from the same; the
    mirror through a wheel (alpha 60 for 0, 105 for 75) too."""
    lqr = runner("lqr")
    mirrors = {0.0: 60.0, 75.0: 105.0}
    for alpha, beta in EDGE_CELLS:
        outcomes = {turn: lqr.run(alpha + turn, beta, **EDGE_EPISODE).recovered
                    for turn in (120.0, 240.0)}
        outcomes[0.0] = edge_episode(alpha, beta)["recovered"]
        if alpha in mirrors:
            outcomes["mirror"] = lqr.run(mirrors[alpha], beta, **EDGE_EPISODE).recovered
        assert len(set(outcomes.values())) == 1, (alpha, beta, outcomes)


def test_time_step_convergence_trajectory(reference_runner, runner):
    default = runner("lqr")
    for alpha in (0.0, 90.0):
        ref = reference_runner.run(alpha, 5.0, 1.5).trajectory
        ours = default.run(alpha, 5.0, 1.5).trajectory
        n = min(len(ref.time), len(ours.time))
        error = np.degrees(np.hypot(ref.tilt_x[:n] - ours.tilt_x[:n],
                                    ref.tilt_y[:n] - ours.tilt_y[:n]))
        # Measured against 0.5 ms: 0.15 deg at most (alpha 0), 0.12 deg
        # after 0.2 s.  A 5 ms step: 0.34 and 0.23 deg (its outcomes on the
        # 216-cell grid are the reference's, its trajectories are not).
        assert error.max() < 0.3, error.max()
        assert error[ours.time[:n] > 0.2].max() < 0.15, error[ours.time[:n] > 0.2].max()


def test_fall_detector_gives_the_numpy_formulas_answers_at_their_edges():
    """The detector runs on Python floats; it must answer as the NumPy
    formulas (cos_tilt and the offset's squared norm) do, also for NaN,
    infinite, zero and unnormalised quaternions and offsets at the limit."""
    from types import SimpleNamespace

    from ballbot_drake.params import load_config
    from ballbot_drake.recovery import FallDetector, cos_tilt

    config = load_config()
    cos_fall = math.cos(math.radians(config.episode.fall_angle_deg))
    limit_sq = config.episode.ball_offset_limit ** 2
    index = SimpleNamespace(body_q=7, ball_q=0)  # ball's q first, then the body's
    detect = FallDetector(index, config)

    def reference(x):  # the NumPy form
        with np.errstate(all="ignore"):
            if not cos_tilt(x[7:11]) >= cos_fall:
                return "tilt"
            d = x[11:14] - x[4:7]
            return "ball_out" if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > limit_sq else None

    rng = np.random.default_rng(0)
    limit = config.episode.ball_offset_limit
    cases = []
    for _ in range(300):
        x = np.zeros(14)
        x[7:11] = rng.normal(size=4) * rng.choice([1e-3, 1.0, 1e3])
        x[7] += rng.choice([0.0, 5.0])  # near upright or anywhere
        x[4:7] = rng.normal(size=3)
        x[11:14] = x[4:7] + rng.normal(size=3) * limit
        cases.append(x)
    for quaternion in ([0, 0, 0, 0], [np.nan, 0, 0, 0], [np.inf, 0, 0, 0], [1, np.inf, 0, 0],
                       [2, 0, 0, 0], [math.cos(0.3), math.sin(0.3), 0, 0]):
        x = np.zeros(14)
        x[7:11] = quaternion
        cases.append(x)
    for offset in (limit, math.nextafter(limit, 1.0), np.nan, np.inf):
        x = np.zeros(14)
        x[7] = 1.0
        x[11] = offset
        cases.append(x)
    answers = [detect(x) for x in cases]
    assert answers == [reference(x) for x in cases]
    assert {"tilt", "ball_out", None} <= set(answers)  # every branch was taken


def test_coordinated_drives_keep_the_torque_direction_and_the_edge_between_wheels(runner):
    """Between a wheel and the direction away from the next (alpha 120), two
    motors saturate together.  Clipped each on its own (the default) the
    torque turns out of the tilt's plane and the LQR falls from 11 deg;
    scaled together (examples/coordinated_drives.yaml) it recovers, with
    never two motors at the current limit at once.  Toward a wheel (alpha
    90) the two saturated motors are symmetric and both ways agree."""
    from ballbot_drake.params import load_config
    from ballbot_drake.paths import REPO_ROOT
    from ballbot_drake.recovery import EpisodeRunner

    coordinated = load_config(REPO_ROOT / "examples" / "coordinated_drives.yaml")
    assert coordinated.motor.saturation == "common_scale"
    per_motor = runner("lqr")
    assert not per_motor.run(120.0, 11.0, 5.0).recovered
    scaled = EpisodeRunner(coordinated, "lqr")
    result = scaled.run(120.0, 11.0, 5.0)
    assert result.recovered
    torque = np.abs(scaled.trajectory().motor_torque)
    at_limit = torque > 0.98 * coordinated.motor.current_torque_limit
    assert at_limit.any() and not (at_limit.sum(axis=0) >= 2).any()
    assert scaled.run(90.0, 13.0, 5.0).recovered == per_motor.run(90.0, 13.0, 5.0).recovered
