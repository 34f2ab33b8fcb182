"""The library's recoveries as demonstrations (training/demonstrations.py): the
position-free LQR base, the teacher's labels, the clone, and a run that starts
from a policy file (train.init_policy)."""

from pathlib import Path

import numpy as np
import pytest
import torch

from ballbot_drake.cli import main
from ballbot_drake.control import design_lqr
from ballbot_drake.controllers.lqr import BALL_SHIFT, position_free_gain
from ballbot_drake.params import load_config

ROOT = Path(__file__).resolve().parents[1]
FREE = ROOT / "examples" / "residual_on_free_lqr.yaml"


def test_the_position_free_gain_ignores_a_shift_of_the_ball_and_is_the_nearest_anchors():
    design = design_lqr(load_config())
    K, S = design.K.reshape(1, 4), design.S
    Kf = position_free_gain(K, S)
    assert np.allclose(Kf @ BALL_SHIFT, 0.0, atol=1e-9)
    rng = np.random.default_rng(0)
    for x in rng.normal(size=(5, 4)):
        d = (S @ BALL_SHIFT) @ x / (BALL_SHIFT @ S @ BALL_SHIFT)  # the nearest anchor
        assert np.allclose(Kf @ x, K @ (x - d * BALL_SHIFT))
        # the anchor is the one of least cost-to-go
        cost = [(x - e * BALL_SHIFT) @ S @ (x - e * BALL_SHIFT) for e in (d - 0.1, d, d + 0.1)]
        assert cost[1] < min(cost[0], cost[2])
    # the tilt and the speeds are fed back as by the LQR at the origin
    x = np.array([0.0, 0.1, 0.2, -0.3])
    assert np.allclose(Kf @ (x + 0.5 * BALL_SHIFT), Kf @ x)


@pytest.fixture(scope="module")
def free_config():
    config = load_config(FREE)
    config.episode.duration = 1.5
    return config


def test_the_teachers_labels_recover_where_the_lqr_falls(free_config):
    """Between the wheels from 15 deg (the position-free LQR's edge there is
    14, the LQR's 10): the library's residual, executed, keeps the robot up
    for 1.5 s; zero residual (the position-free LQR alone) falls.  In the
    LQR's region the label is zero."""
    from ballbot_drake.gym_env import BallbotRecoveryEnv
    from ballbot_drake.training.demonstrations import LibraryTeacher, collect

    demos = collect(free_config, [(120.0, 15.0)], noise_sigma=0.0, progress=False)
    assert len(demos.obs) == 75 and demos.obs.shape[1] == 7  # the whole 1.5 s
    assert np.all(np.abs(demos.actions) <= 1.0) and np.abs(demos.actions[0]).max() > 0.1
    env = BallbotRecoveryEnv(free_config)
    env.reset(options={"alpha_deg": 120.0, "beta_deg": 15.0})
    for _ in range(75):
        *_, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert info["fell"], "the position-free LQR alone should fall from 15 deg at 120 deg"
    teacher = LibraryTeacher(free_config)
    assert np.all(teacher.residual(np.array([0.0, 0.03, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])) == 0)
    with pytest.raises(ValueError, match="lqr_free"):
        collect(load_config(), [(90.0, 5.0)], progress=False)


def test_the_clone_fits_and_runs_as_the_compound_on_its_base(free_config, tmp_path):
    """``ballbot library clone`` writes the clone, its data and its fit; the
    fit follows the labels; the compound runs the clone on its base and
    refuses it on another."""
    from ballbot_drake.recovery import EpisodeRunner
    from ballbot_drake.training.demonstrations import Demonstrations, clone

    short = tmp_path / "short.yaml"
    short.write_text(FREE.read_text() + "episode:\n  duration: 1.5\n")
    out = tmp_path / "clone"
    assert main(["library", "clone", "--out", str(out), "--episodes", "2", "--epochs", "2",
                 "--no-progress", "--config", str(short)]) == 0
    for name in ("policy.pt", "policy.json", "demonstrations.npz", "clone.png"):
        assert (out / name).stat().st_size > 0, name
    data = np.load(out / "demonstrations.npz")
    assert data["obs"].shape[1] == 7 and len(data["obs"]) == len(data["actions"]) > 40
    demos = Demonstrations(data["obs"], data["actions"], [], [])
    actor, losses = clone(demos, epochs=60, batch_size=32, seed=0)
    assert losses[-1][0] < 0.2 * losses[0][0]  # it fits
    with torch.no_grad():
        fitted = actor(torch.as_tensor(demos.obs[:20])).numpy()
    assert np.abs(fitted - demos.actions[:20]).mean() < 0.1
    result = EpisodeRunner(free_config, "compound", str(out / "policy.pt")).run(90.0, 5.0, 1.0)
    assert not result.fell
    assert main(["simulate", "--controller", "compound", "--policy", str(out / "policy.pt"),
                 "--beta", "5", "--duration", "0.1"]) == 2


def test_clone_refuses_a_config_without_the_free_base(tmp_path, capsys):
    assert main(["library", "clone", "--out", str(tmp_path / "x"), "--episodes", "2"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "lqr_free" in lines[0], lines
    assert main(["library", "clone", "--out", str(tmp_path / "x"), "--episodes", "1",
                 "--config", str(FREE)]) == 2
    assert not (tmp_path / "x").exists()


def test_a_run_starts_from_a_policy_file(tmp_path):
    """train.init_policy: the run's actor (and its target) start as the file's;
    a file of another network, or an algorithm without a deterministic actor,
    is refused in one line before anything is written."""
    import gymnasium as gym

    from ballbot_drake.networks import Actor
    from ballbot_drake.policy_file import load_policy, save_policy
    from ballbot_drake.training.config import load_training_config
    from ballbot_drake.training.errors import TrainingError
    from ballbot_drake.training.loop import train

    pendulum = ROOT / "training" / "configs" / "pendulum.yaml"
    env = gym.make("Pendulum-v1")
    torch.manual_seed(5)
    start = Actor(3, 1, (16, 16), False, None)  # pendulum.yaml's network, smaller
    save_policy(tmp_path / "start.pt", start, env)
    small = {"ddpg.hidden_sizes": [16, 16], "ddpg.batch_size": 16, "ddpg.learning_starts": 1000,
             "ddpg.warmup_steps": 0, "ddpg.warmup": "actor", "train.total_steps": 50,
             "train.eval_every": 1000, "train.eval_episodes": 1,
             "train.init_policy": str(tmp_path / "start.pt")}
    train(load_training_config(pendulum, small), tmp_path / "run", progress=False)
    trained = load_policy(tmp_path / "run" / "policy.pt").actor.state_dict()
    for key, value in start.state_dict().items():  # no update before learning_starts
        assert torch.equal(trained[key], value), key
    with pytest.raises(TrainingError, match="init_policy"):
        train(load_training_config(pendulum, {**small, "ddpg.hidden_sizes": [8, 8]}),
              tmp_path / "other", progress=False)
    with pytest.raises(TrainingError, match="deterministic actor"):
        train(load_training_config(pendulum, {**small, "algorithm": "sac"}),
              tmp_path / "sac", progress=False)
    assert not (tmp_path / "other").exists() and not (tmp_path / "sac").exists()
    env.close()
