"""The shipped compound policy: it loads, its metadata is complete, and it
does what its metadata claims on tilts where the LQR alone falls."""

import json
import subprocess

import pytest

from ballbot_drake.maps import file_sha256
from ballbot_drake.paths import DEFAULT_POLICY, TRAINING_DIR
from ballbot_drake.policy import load_policy
from ballbot_drake.training.config import load_training_config

META = DEFAULT_POLICY.with_suffix(".json")


@pytest.fixture(scope="module")
def meta():
    return json.loads(META.read_text())


def test_metadata_is_complete(meta):
    for field in ("training_config", "seed", "steps", "wall_time_s", "git_commit",
                  "final_evaluation", "lqr", "compound", "only_compound_cells"):
        assert field in meta, field
    assert meta["training_config"]["train"]["seed"] == meta["seed"]
    # The best evaluated actor of its run (best_policy.pt), at or before its end.
    assert meta["steps"] <= meta["training_config"]["train"]["total_steps"]
    assert len(meta["git_commit"]) == 40
    # The report grid's numbers are consistent with each other.
    grid = meta["report_grid"]
    cells = round(360 / grid["alpha_step"]) * round(grid["beta_max"] / grid["beta_step"])
    for name in ("lqr", "compound"):
        assert meta[name]["cells"] == cells
        assert meta[name]["recovered_fraction"] == pytest.approx(
            meta[name]["recovered_cells"] / cells)
    assert meta["only_compound"] == len(meta["only_compound_cells"]) > 0
    # The maps were made with this very policy file.
    assert meta["compound"]["policy_sha256"] == file_sha256(DEFAULT_POLICY)
    assert meta["compound"]["recovered_cells"] - meta["lqr"]["recovered_cells"] == (
        meta["only_compound"] - meta["only_lqr"])


def test_trained_with_the_papers_hyperparameters(meta):
    paper = load_training_config(TRAINING_DIR / "configs" / "paper.yaml")
    used = meta["training_config"]["ddpg"]
    for field, value in used.items():
        ours = getattr(paper.ddpg, field)
        if isinstance(value, list):
            ours, value = list(ours), list(value)
        assert ours == value, field


def test_trained_at_a_commit_of_this_repository(meta):
    try:
        out = subprocess.run(["git", "cat-file", "-t", meta["git_commit"]],
                             capture_output=True, text=True, cwd=TRAINING_DIR)
    except OSError:
        pytest.skip("git is not available")
    if out.returncode != 0 and "not a git repository" in out.stderr:
        pytest.skip("not a git checkout")
    shallow = subprocess.run(["git", "rev-parse", "--is-shallow-repository"],
                             capture_output=True, text=True, cwd=TRAINING_DIR)
    if out.returncode != 0 and shallow.stdout.strip() == "true":
        pytest.skip("a shallow clone: the training commit may predate its history")
    assert out.stdout.strip() == "commit", out.stderr


def test_policy_loads_and_matches_the_env():
    import gymnasium as gym
    import numpy as np

    import ballbot_drake.gym_env  # noqa: F401

    policy = load_policy(DEFAULT_POLICY)
    env = gym.make(policy.env_id)
    assert policy.env_id == "BallbotRecovery-v0"
    assert policy.obs_dim == env.observation_space.shape[0]
    np.testing.assert_allclose(policy.action_low, env.action_space.low)
    np.testing.assert_allclose(policy.action_high, env.action_space.high)
    obs, _ = env.reset(seed=0)
    action = policy.act(obs)
    env.close()
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
    # It is trained, not the near-zero initial actor: on a tilted state it acts.
    tilted = np.zeros_like(obs)
    tilted[0] = 1.0
    assert np.abs(policy.act(tilted)).max() > 0.05


POLICY = str(DEFAULT_POLICY)


def test_compound_recovers_where_the_lqr_falls(meta, runner):
    """Three of the metadata's only-compound cells (spread over alpha), re-run
    here: the LQR falls and the shipped compound controller recovers."""
    cells = meta["only_compound_cells"]
    picks = [cells[0], cells[len(cells) // 2], cells[-1]]
    duration = meta["report_grid"]["duration_s"]
    lqr = runner("lqr")
    compound = runner("compound", policy=POLICY)
    for alpha, beta in picks:
        assert lqr.run(alpha, beta, duration).fell, (alpha, beta)
        result = compound.run(alpha, beta, duration)
        assert result.recovered and not result.fell, (alpha, beta, result)


def test_compound_keeps_what_the_lqr_recovers(runner):
    compound = runner("compound", policy=POLICY)
    for alpha, beta in ((90.0, 8.0), (255.0, 10.0)):
        assert compound.run(alpha, beta).recovered, (alpha, beta)


@pytest.mark.parametrize("alpha, beta", [(250.0, 8.0), (40.0, 10.0), (310.0, 11.0)])
def test_compound_comes_to_rest_after_a_recovery(runner, alpha, beta):
    """From 10 s to 30 s after a recovery the compound controller rests like
    the LQR: tilt at most 0.3 deg, the ball at most 0.03 m/s (directions
    off the evaluation and report grids).  Without the residual gate the
    policy trained without it wanders by about 3.3 deg, the ball rolling at
    0.3 m/s (docs/results.md)."""
    import numpy as np

    result = runner("compound", policy=POLICY).run(alpha, beta, 30.0)
    assert result.recovered, result.summary()
    traj = result.trajectory
    late = traj.time >= 10.0
    speed = np.hypot(*np.gradient(traj.ball_xy, traj.time, axis=1))
    assert np.degrees(traj.beta[late]).max() <= 0.3
    assert speed[late].max() <= 0.03


def test_the_randomised_policy_ships_loads_and_recovers_where_the_lqr_falls(runner):
    """training/policies/compound_ddpg_dr.pt (domain randomisation,
    paper_dr.yaml): its metadata names the ranges it was trained on, and on
    the nominal robot it recovers two tilts the LQR falls from."""
    import json

    from ballbot_drake.paths import DEFAULT_POLICY
    from ballbot_drake.policy import load_policy

    path = DEFAULT_POLICY.parent / "compound_ddpg_dr.pt"
    meta = json.loads(path.with_suffix(".json").read_text())
    dr = meta["training_config"]["domain_randomization"]
    assert dr["variants"] == 8 and dr["body_mass"] == [0.8, 1.2]
    policy = load_policy(path)
    compound = runner("compound", policy=policy)
    for alpha, beta in ((0.0, 11.0), (105.0, 11.0)):
        assert not runner("lqr").run(alpha, beta, 5.0).recovered
        assert compound.run(alpha, beta, 5.0).recovered
