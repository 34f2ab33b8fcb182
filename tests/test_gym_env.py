"""The gym adapter and the policy inside the diagram."""

import copy
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator

import ballbot_drake.gym_env  # noqa: F401  (registers BallbotRecovery-v0)
from ballbot_drake.gym_env import ENV_ID, BallbotRecoveryEnv
from ballbot_drake.params import load_config
from ballbot_drake.policy import PolicySystem, load_policy, normalize_observation
from ballbot_drake.policy_file import PolicyFileError
from ballbot_drake.recovery import EpisodeRunner


@pytest.fixture(scope="module")
def env():
    env = gym.make(ENV_ID)
    yield env
    env.close()


def test_env_checkers_pass(env):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)


def test_spaces_reward_and_outcome_info(env):
    obs, info = env.reset(seed=3, options={"alpha_deg": 30.0, "beta_deg": 5.0})
    assert env.action_space.shape == (2,) and np.all(env.action_space.high == 1.0)
    assert obs.shape == (7,) and info["beta_deg"] == 5.0 and not info["fell"]
    assert info["tilt_deg"] == pytest.approx(5.0, abs=1e-6)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.zeros(2))
        # The paper's reward: c - |beta| (rad), c = 0.7.
        assert reward == pytest.approx(0.7 - math.radians(info["tilt_deg"]), abs=1e-9)
        total += reward
        steps += 1
        if terminated or truncated:
            break
    # LQR alone (zero residual) recovers from 5 degrees; truncated at 5 s.
    assert truncated and not terminated and steps == 250
    assert info["recovered"] and not info["fell"]


def test_fall_terminates(env):
    env.reset(seed=0, options={"alpha_deg": 0.0, "beta_deg": 30.0})
    for _ in range(250):
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert terminated and info["fell"] and not info["recovered"]
    assert info["fall_reason"] in ("tilt", "ball_out")


def test_nan_action_ends_the_episode_as_failed(env):
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.array([np.nan, 0.0]))
    assert terminated and info["fall_reason"] == "policy_nan" and not info["recovered"]


def test_reset_draws_from_the_configured_range_and_is_seeded(env):
    g = env.unwrapped.config.gym
    draws = [env.reset(seed=s)[1] for s in range(6)]
    assert all(0 <= d["alpha_deg"] < 360 for d in draws)
    assert all(g.reset_beta_min_deg <= d["beta_deg"] <= g.reset_beta_max_deg for d in draws)
    assert env.reset(seed=4)[1]["beta_deg"] == draws[4]["beta_deg"]
    with pytest.raises(ValueError):
        env.reset(options={"gamma": 3})


def test_eval_reset_options(env):
    options = env.unwrapped.eval_reset_options
    g = env.unwrapped.config.gym
    assert len(options) == len(g.eval_alphas_deg) * len(g.eval_betas_deg)


def test_policy_system_output_equals_the_actor(env, tmp_path, random_policy):
    policy = load_policy(random_policy(tmp_path / "p.pt", env))
    system = PolicySystem(policy, env.unwrapped.config)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    obs = np.array([0.05, -0.1, 0.3, 0.2, -0.002, 0.1, -0.05])
    system.get_input_port(0).FixValue(context, obs)
    simulator.AdvanceTo(0.001)  # the sample at t = 0
    held = system.get_output_port(0).Eval(context)
    # The policy acts in the canonical wedge it was saved with (the env's
    # default): the observation moved in, the action moved back.
    from ballbot_drake.symmetry import CanonicalFrame

    assert policy.residual_wedge_deg == 120.0
    G, moved = CanonicalFrame([90.0, 210.0, 330.0], 120.0).observation(obs)
    assert not np.allclose(G, np.eye(2))  # this tilt lies outside that wedge
    with torch.no_grad():
        expected = policy.actor(torch.tensor(normalize_observation(moved), dtype=torch.float32))
    scale = env.unwrapped.config.gym.action_amplitude
    np.testing.assert_allclose(held, scale * G.T @ expected.numpy().astype(float), rtol=1e-12)
    # In the robot's frame it is the actor's output itself.
    policy.residual_wedge_deg = None
    system = PolicySystem(policy, env.unwrapped.config)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    system.get_input_port(0).FixValue(context, obs)
    simulator.AdvanceTo(0.001)
    with torch.no_grad():
        expected = policy.actor(torch.tensor(normalize_observation(obs), dtype=torch.float32))
    np.testing.assert_allclose(system.get_output_port(0).Eval(context),
                               scale * expected.numpy().astype(float), rtol=1e-12)


def test_gym_and_diagram_rollouts_agree(env, tmp_path, random_policy, runner):
    path = random_policy(tmp_path / "p.pt", env, scale=0.05)
    policy = load_policy(path)
    obs, _ = env.reset(options={"alpha_deg": 210.0, "beta_deg": 6.0})
    gym_tilt = []
    for _ in range(100):  # 2 s
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            break  # a fall stops the gym mid-step: compare whole steps only
        gym_tilt.append(info["tilt_deg"])
    assert len(gym_tilt) > 50
    # The diagram blends the residual across the wedge's edges (toward a
    # wheel, as here, from the start); the gym env, whose agent holds the
    # actor, does not (symmetry.py).  Without the blend they agree.
    config = copy.deepcopy(env.unwrapped.config)
    config.controller.residual_wedge_blend_deg = 0.0
    compound = EpisodeRunner(config, "compound", policy)
    result = compound.run(210.0, 6.0, 2.0, stop_on_fall=False)
    traj = result.trajectory
    # The diagram logs every 10 ms; the gym steps every 20 ms.
    diagram_tilt = np.degrees(traj.beta[2::2][:len(gym_tilt)])
    np.testing.assert_allclose(diagram_tilt, gym_tilt[:len(diagram_tilt)], atol=1e-9)
    # ... and the residual really acted: LQR alone moves differently.
    lqr = runner("lqr").run(210.0, 6.0, 2.0).trajectory  # the default config, as env's
    assert np.abs(np.degrees(lqr.beta[2::2][:len(gym_tilt)]) - gym_tilt).max() > 0.05


def test_wrong_observation_size_is_refused(env, tmp_path, random_policy):
    policy = load_policy(random_policy(tmp_path / "p5.pt", env, obs_dim=5))
    with pytest.raises(PolicyFileError, match="observations of size"):
        PolicySystem(policy)


def test_sb3_td3_trains_on_it_unchanged():
    from stable_baselines3 import DDPG, TD3

    for algo in (TD3, DDPG):
        env = BallbotRecoveryEnv()
        model = algo("MlpPolicy", env, learning_starts=50, train_freq=50, gradient_steps=5,
                     seed=0, verbose=0)
        model.learn(total_timesteps=150)
        action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
        assert action.shape == (2,)


def test_symmetry_transforms_are_a_group_and_match_the_dynamics():
    from ballbot_drake.gym_env import symmetry_matrices, transform_observations

    mats = symmetry_matrices([90.0, 210.0, 330.0])
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, 7)) * 0.5
    for G in mats:
        np.testing.assert_allclose(G @ G.T, np.eye(2), atol=1e-12)
        back = transform_observations(transform_observations(obs, G), G.T)
        np.testing.assert_allclose(back, obs, atol=1e-9)
    # The robot moved by a symmetry behaves as the symmetry says: LQR alone
    # from alpha and from alpha + 120 and + 240 deg (rotations), and from
    # alpha mirrored through wheel 0's direction (90 deg).  The model has the
    # robot's symmetry exactly (the ball mesh's cube symmetry is turned to
    # hold it: contact.ball_mesh_diagonal_up), so all agree to rounding
    # (measured 7e-8 deg); with the mesh in Drake's default pose the
    # rotations are off (a wrong transform would be off by degrees: the
    # wrong rotation sense gives ~10 deg here).
    def tilt_errors_deg(env):
        def rollout(alpha):
            o, _ = env.reset(options={"alpha_deg": alpha, "beta_deg": 6.0})
            out = [o]
            for _ in range(25):  # 0.5 s
                o = env.step(np.zeros(2))[0]
                out.append(o)
            return np.array(out)

        base = rollout(20.0)
        errs = []
        for G, alpha in ((mats[1], 140.0), (mats[2], 260.0), (mats[3], 160.0)):
            moved = transform_observations(base, G)
            # Tilt observations are scaled by 1/0.2 rad.
            errs.append(math.degrees(np.abs(moved - rollout(alpha))[:, :2].max() * 0.2))
        return errs

    # The observations in the robot's frame (the default env moves them
    # into a canonical wedge, where these rollouts would all look alike).
    config = load_config()
    config.controller.residual_wedge_deg = None
    robot_frame = BallbotRecoveryEnv(config)
    rot120, rot240, mirror = tilt_errors_deg(robot_frame)
    robot_frame.close()
    assert max(rot120, rot240, mirror) < 1e-5, (rot120, rot240, mirror)
    config.contact.ball_mesh_diagonal_up = False
    plain = BallbotRecoveryEnv(config)
    plain_rot120, plain_rot240, _ = tilt_errors_deg(plain)
    plain.close()
    assert min(plain_rot120, plain_rot240) > 1e-3, (plain_rot120, plain_rot240)


def test_augmented_minibatches(env):
    augment = env.unwrapped.augment_batch
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(64, 7)).astype(np.float32) * 0.3
    act = rng.uniform(-1, 1, size=(64, 2)).astype(np.float32)
    o2, a2, n2 = augment(obs, act, obs, rng)
    assert o2.shape == obs.shape and np.all(np.abs(a2) <= 1.0)
    # Invariants survive: the height, and the tilt's magnitude.
    np.testing.assert_allclose(o2[:, 4], obs[:, 4], rtol=1e-6)
    np.testing.assert_allclose(np.hypot(o2[:, 0], o2[:, 1]), np.hypot(obs[:, 0], obs[:, 1]),
                               rtol=1e-5)
    assert not np.allclose(o2, obs)
