"""Training on many environment workers (train.env_workers, training/workers.py)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballbot_drake.params import ConfigError
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.config import load_training_config
from ballbot_drake.training.loop import train
from ballbot_drake.training.workers import episode_rng

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = ROOT / "training" / "configs" / "pendulum.yaml"
BENCH_ENV = ROOT / "benchmarks" / "bench_env.yaml"

# Pendulum-v1 (200-step episodes), small networks, uniform warm-up and OU
# noise (so the episodes' own streams are used), fractional updates.
SMALL = {
    "ddpg.hidden_sizes": [32, 32], "ddpg.batch_size": 32, "ddpg.buffer_size": 2000,
    "ddpg.learning_starts": 100, "ddpg.warmup_steps": 150, "ddpg.warmup": "uniform",
    "ddpg.noise_type": "ou", "ddpg.noise_sigma": 0.3, "ddpg.gradient_steps_per_env_step": 0.5,
    "ddpg.critic_burn_in_steps": 20, "train.eval_every": 300, "train.eval_episodes": 1,
    "train.checkpoint_every": 10**6, "train.seed": 5,
}


def run(tmp_path, name, steps, **changes):
    config = load_training_config(PENDULUM, {**SMALL, "train.total_steps": steps, **changes})
    result = train(config, tmp_path / name, progress=False)
    return result, read_checkpoint(tmp_path / name / CHECKPOINT)


def rows(saved) -> np.ndarray:
    """The buffer's transitions, one row each (obs, action, reward, next obs, done)."""
    b = saved["buffer"]
    return np.hstack([b[k].numpy() for k in ("obs", "actions", "rewards", "next_obs",
                                              "terminated")])


def sorted_rows(saved) -> np.ndarray:
    r = rows(saved)
    return r[np.lexsort(r.T[::-1])]


def test_in_the_warm_up_two_workers_store_the_transitions_of_one(tmp_path):
    """While the actions do not depend on the actor, an episode is the same
    whichever worker runs it: the same transitions, in another order."""
    warm = {"ddpg.warmup_steps": 400, "ddpg.learning_starts": 400}
    _, one = run(tmp_path, "one", 400, **warm, **{"train.env_workers": 1})
    _, two = run(tmp_path, "two", 400, **warm, **{"train.env_workers": 2})
    assert one["counters"]["episodes_started"] == 2 and two["counters"]["episodes_started"] == 2
    assert rows(one).shape == rows(two).shape == (400, 3 + 1 + 1 + 3 + 1)
    assert not np.array_equal(rows(one), rows(two))  # interleaved in rounds
    np.testing.assert_array_equal(sorted_rows(one), sorted_rows(two))


def test_two_workers_are_reproducible_from_the_seed(tmp_path):
    """With learning: the same seed gives the same buffer and weights, however
    the workers' replies are timed; another seed does not."""
    _, a = run(tmp_path, "a", 500, **{"train.env_workers": 2})
    _, b = run(tmp_path, "b", 500, **{"train.env_workers": 2})
    _, c = run(tmp_path, "c", 500, **{"train.env_workers": 2, "train.seed": 6})
    assert a["agent"]["n_updates"] == b["agent"]["n_updates"] > 150
    np.testing.assert_array_equal(rows(a), rows(b))
    for key, value in a["agent"]["actor"].items():
        np.testing.assert_array_equal(value.numpy(), b["agent"]["actor"][key].numpy())
    assert not np.array_equal(rows(a), rows(c))


@pytest.mark.xdist_group("ray")  # one local Ray at a time (tests/test_maps.py)
def test_the_ray_backend_gives_the_process_backends_run(tmp_path):
    pytest.importorskip("ray")
    _, proc = run(tmp_path, "proc", 300, **{"train.env_workers": 2})
    _, ray_run = run(tmp_path, "ray", 300, **{"train.env_workers": 2, "train.backend": "ray"})
    np.testing.assert_array_equal(rows(proc), rows(ray_run))


def test_a_run_on_workers_resumes_with_new_episodes(tmp_path):
    config = load_training_config(PENDULUM, {**SMALL, "train.total_steps": 300,
                                             "train.env_workers": 2,
                                             "train.checkpoint_every": 100})
    train(config, tmp_path / "r", progress=False)
    first = read_checkpoint(tmp_path / "r" / CHECKPOINT)["counters"]
    assert first["step"] == 300 and first["episodes_started"] == 2 and first["episodes_done"] == 0
    config.train.total_steps = 500
    result = train(config, tmp_path / "r", resume=True, progress=False)
    after = read_checkpoint(tmp_path / "r" / CHECKPOINT)["counters"]
    assert result.steps == 500
    # the two episodes in flight were left; two new ones (seeds 7, 8) ran 100 steps each
    assert after["episodes_started"] == 4 and after["episodes_done"] == 0


def test_episode_streams_differ_by_episode_and_seed():
    a, b, c = episode_rng(0, 0).random(4), episode_rng(0, 1).random(4), episode_rng(1, 0).random(4)
    assert not np.allclose(a, b) and not np.allclose(a, c)
    np.testing.assert_array_equal(a, episode_rng(0, 0).random(4))


def test_randomised_ballbot_on_two_workers(tmp_path):
    """The real env, on randomised robots, in two worker processes."""
    config = load_training_config(ROOT / "training" / "configs" / "paper_dr.yaml", {
        "env_config": str(BENCH_ENV), "domain_randomization.variants": 2,
        "train.total_steps": 40, "train.env_workers": 2, "train.eval_every": 10**6,
        "ddpg.learning_starts": 10, "ddpg.warmup_steps": 20, "ddpg.batch_size": 8})
    result = train(config, tmp_path / "dr", progress=False)
    saved = read_checkpoint(tmp_path / "dr" / CHECKPOINT)
    assert result.steps == 40 and saved["buffer"]["size"] == 40
    assert np.all(np.isfinite(rows(saved)))
    assert saved["agent"]["n_updates"] > 0


@pytest.mark.parametrize("changes, message", [
    ({"train.env_workers": -1}, "train.env_workers"),
    ({"train.env_workers": 2, "train.backend": "dask"}, "train.backend"),
    ({"train.backend": "ray"}, "needs train.env_workers"),
    ({"train.env_workers": 2, "train.ray_address": "head:6379"}, "needs train.backend: ray"),
    ({"train.env_workers": 2, "train.async_env": True}, "exclude each other"),
])
def test_impossible_worker_settings_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        load_training_config(PENDULUM, changes)


def test_cli_refuses_bad_workers_with_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ballbot_drake", "train", "--env",
                           "Pendulum-v1", "--workers", "0", "--out", str(tmp_path / "x")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if "note:" not in line]
    assert len(lines) == 1 and "--workers" in lines[0] and "at least 1" in lines[0]
