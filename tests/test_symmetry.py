"""The residual in a canonical wedge (symmetry.py): the compound
controller gets the robot's symmetry exactly."""

import math

import numpy as np
import pytest

from ballbot_drake.params import ConfigError, load_config, validate
from ballbot_drake.symmetry import (
    CanonicalFrame,
    mirror_line_directions_deg,
    move_observation,
    symmetry_matrices,
    wedge_centres_deg,
)

WHEELS = [90.0, 210.0, 330.0]


def direction_deg(v) -> float:
    return math.degrees(math.atan2(v[1], v[0])) % 360.0


def test_wedges_lie_between_the_mirror_lines():
    assert mirror_line_directions_deg(WHEELS) == [30.0, 90.0, 150.0, 210.0, 270.0, 330.0]
    assert mirror_line_directions_deg([0.0, 120.0, 240.0]) == [0.0, 60.0, 120.0, 180.0, 240.0,
                                                               300.0]
    assert wedge_centres_deg(WHEELS) == [0.0, 60.0, 120.0, 180.0, 240.0, 300.0]


@pytest.mark.parametrize("centre", [0.0, 60.0, 120.0, 300.0])
def test_every_tilt_is_moved_into_the_wedge(centre):
    frame = CanonicalFrame(WHEELS, centre)
    for alpha in np.arange(0.5, 360.0, 7.0):
        obs = np.zeros(7)
        obs[:2] = 0.1 * np.array([math.cos(math.radians(alpha)), math.sin(math.radians(alpha))])
        G, moved = frame.observation(obs)
        off = (direction_deg(moved[:2]) - centre + 180.0) % 360.0 - 180.0
        assert abs(off) <= 30.0 + 1e-9, (alpha, off)
        assert any(np.array_equal(G, M) for M in frame.mats)
        np.testing.assert_allclose(np.linalg.norm(moved[:2]), 0.1, rtol=1e-12)


def random_actor(seed=3):
    """A fixed random nonlinear map, far from equivariant."""
    rng = np.random.default_rng(seed)
    W1, W2 = rng.normal(size=(16, 7)), rng.normal(size=(2, 16))
    return lambda obs: np.tanh(W2 @ np.tanh(W1 @ obs))


@pytest.mark.parametrize("blend", [0.0, 10.0])
def test_the_canonical_policy_is_equivariant(blend):
    """f(s) = G(s)^T pi(G(s) s) (blended across the wedge's edges or not)
    commutes with the group for any pi: here a random nonlinear map."""
    frame = CanonicalFrame(WHEELS, 120.0, blend)
    rng = np.random.default_rng(3)
    pi = random_actor()

    def canonical(obs):
        return frame.act(pi, obs)

    for _ in range(50):
        s = rng.normal(size=7) * 0.2
        for H in symmetry_matrices(WHEELS):
            np.testing.assert_allclose(canonical(move_observation(s, H)), H @ canonical(s),
                                       atol=1e-12)
    # ... and pi alone is not (so the check can fail).
    s = rng.normal(size=7) * 0.2
    H = symmetry_matrices(WHEELS)[1]
    assert np.abs(pi(move_observation(s, H)) - H @ pi(s)).max() > 1e-2


def tilted(alpha_deg, beta_deg=12.0, rest=(0.3, -0.2, 0.5, 0.1, 0.05)):
    """An observation tilted beta toward alpha, with the given rates etc."""
    a = math.radians(alpha_deg)
    return np.concatenate([math.radians(beta_deg) * np.array([math.cos(a), math.sin(a)]), rest])


@pytest.mark.parametrize("line", [90.0, 150.0, 210.0, 30.0])
def test_the_blend_makes_the_residual_continuous_across_a_mirror_line(line):
    """Without the blend the action jumps where the wedge changes; with it,
    it is continuous there, and mirror-symmetric for a mirror-symmetric
    observation on the line."""
    pi = random_actor()
    eps = 1e-7
    jump = {blend: np.abs(CanonicalFrame(WHEELS, 120.0, blend).act(pi, tilted(line - eps))
                          - CanonicalFrame(WHEELS, 120.0, blend).act(pi, tilted(line + eps))).max()
            for blend in (0.0, 10.0)}
    assert jump[0.0] > 1e-2
    assert jump[10.0] < 1e-5
    d = 2.0 * math.radians(line)
    M = np.array([[math.cos(d), math.sin(d)], [math.sin(d), -math.cos(d)]])
    u = np.array([math.cos(d / 2), math.sin(d / 2)])  # along the line
    on_line = tilted(line, rest=(*(0.3 * u), 0.5, *(0.1 * u)))
    np.testing.assert_allclose(move_observation(on_line, M), on_line, atol=1e-12)
    action = CanonicalFrame(WHEELS, 120.0, 10.0).act(pi, on_line)
    np.testing.assert_allclose(M @ action, action, atol=1e-12)
    assert np.abs(M @ CanonicalFrame(WHEELS, 120.0, 0.0).act(pi, on_line) -
                  CanonicalFrame(WHEELS, 120.0, 0.0).act(pi, on_line)).max() > 1e-2


def test_the_blend_leaves_the_wedges_inside_alone():
    pi = random_actor()
    for alpha in (100.0 + 1e-9, 120.0, 140.0 - 1e-9, 20.0, 345.0):  # >= 10 deg from an edge
        np.testing.assert_array_equal(CanonicalFrame(WHEELS, 120.0, 10.0).act(pi, tilted(alpha)),
                                      CanonicalFrame(WHEELS, 120.0, 0.0).act(pi, tilted(alpha)))
    inside = tilted(95.0)
    assert np.abs(CanonicalFrame(WHEELS, 120.0, 10.0).act(pi, inside)
                  - CanonicalFrame(WHEELS, 120.0, 0.0).act(pi, inside)).max() > 1e-3


@pytest.mark.parametrize("blend", [-1.0, 31.0, float("nan")])
def test_bad_blends_are_refused(blend):
    config = load_config()
    config.controller.residual_wedge_blend_deg = blend
    with pytest.raises(ConfigError, match="residual_wedge_blend_deg"):
        validate(config)
    with pytest.raises(ValueError, match="blend"):
        CanonicalFrame(WHEELS, 120.0, blend)


def test_a_recovery_toward_a_wheel_stays_on_its_line():
    """Toward a wheel the start is mirror-symmetric.  The shipped policy with
    the blend keeps the tilt on the wheel's line; without it the residual
    chattered across the line (docs/results.md)."""
    from ballbot_drake.paths import DEFAULT_POLICY
    from ballbot_drake.recovery import EpisodeRunner

    off = {}
    for blend in (0.0, 10.0):
        config = load_config()
        config.controller.residual_wedge_blend_deg = blend
        traj = EpisodeRunner(config, "compound", str(DEFAULT_POLICY)).run(
            90.0, 10.0, 0.6, stop_on_fall=False).trajectory
        tilt = np.stack([traj.tilt_x, traj.tilt_y], axis=1)
        big = np.linalg.norm(tilt, axis=1) > math.radians(3.0)
        off[blend] = np.abs(tilt[big, 0]).max() / np.linalg.norm(tilt[big], axis=1).min()
    assert off[10.0] < 1e-3, off
    assert off[0.0] > 2e-2, off


def test_a_zero_tilt_keeps_the_robots_frame():
    G = CanonicalFrame(WHEELS, 60.0).element(np.zeros(7))
    np.testing.assert_array_equal(G, np.eye(2))


@pytest.mark.parametrize("centre, wheels, message", [
    (45.0, WHEELS, "must be one of 0, 60, 120, 180, 240, 300"),
    (float("nan"), WHEELS, "residual_wedge_deg. must be finite"),
    (60.0, [90.0, 200.0, 330.0], "needs three wheels 120 deg apart"),
])
def test_bad_wedges_are_refused(centre, wheels, message):
    config = load_config()
    config.controller.residual_wedge_deg = centre
    config.robot.wheel_azimuths_deg = wheels
    with pytest.raises(ConfigError, match=message):
        validate(config)


def test_the_canonical_compound_is_symmetric(tmp_path, random_policy):
    """A (random, non-equivariant) policy in the canonical wedge: a recovery
    toward alpha + 120 deg, and the mirror image through a wheel, are the
    recovery toward alpha moved; the same actor in the robot's frame is not."""
    import copy

    from ballbot_drake.gym_env import BallbotRecoveryEnv
    from ballbot_drake.policy import load_policy
    from ballbot_drake.recovery import EpisodeRunner

    config = load_config()
    assert config.controller.residual_wedge_deg == 120.0  # the default
    env = BallbotRecoveryEnv(config)
    canonical = load_policy(random_policy(tmp_path / "p.pt", env, scale=0.5))
    env.close()
    assert canonical.residual_wedge_deg == 120.0  # recorded from the env it was saved with
    robot_frame = copy.copy(canonical)
    robot_frame.residual_wedge_deg = None
    mats = symmetry_matrices(WHEELS)

    def tilt_errors_deg(policy):
        runner = EpisodeRunner(config, "compound", policy)

        def tilt(alpha):
            traj = runner.run(alpha, 7.0, 1.0, stop_on_fall=False).trajectory
            return np.stack([traj.tilt_x, traj.tilt_y], axis=1)

        base_tilt = tilt(20.0)
        return [np.degrees(np.abs(base_tilt @ G.T - tilt(alpha)).max())
                for G, alpha in ((mats[1], 140.0), (mats[3], 160.0))]

    assert max(tilt_errors_deg(canonical)) < 1e-5
    assert min(tilt_errors_deg(robot_frame)) > 1e-2


def test_the_policy_file_records_its_frame(tmp_path, random_policy):
    """A policy acts in the frame it was trained in: the file records it, and
    one without the record (older files, other envs) acts in the robot's."""
    import torch

    from ballbot_drake.gym_env import BallbotRecoveryEnv
    from ballbot_drake.policy import PolicySystem, load_policy
    from ballbot_drake.policy_file import PolicyFileError, atomic_torch_save

    config = load_config()
    config.controller.residual_wedge_deg = 60.0
    env = BallbotRecoveryEnv(config)
    path = random_policy(tmp_path / "p.pt", env)
    env.close()
    assert load_policy(path).residual_wedge_deg == 60.0
    data = torch.load(path, weights_only=True)
    del data["residual_wedge_deg"]
    atomic_torch_save(data, tmp_path / "old.pt")
    assert load_policy(tmp_path / "old.pt").residual_wedge_deg is None
    data["residual_wedge_deg"] = "sideways"
    atomic_torch_save(data, tmp_path / "bad.pt")
    with pytest.raises(PolicyFileError, match="residual_wedge_deg"):
        load_policy(tmp_path / "bad.pt")
    data["residual_wedge_deg"] = 45.0  # no wedge of these wheels
    atomic_torch_save(data, tmp_path / "odd.pt")
    with pytest.raises(PolicyFileError, match="canonical wedge this robot does not have"):
        PolicySystem(load_policy(tmp_path / "odd.pt"), load_config())
