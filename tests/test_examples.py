"""Each example runs on a tiny budget."""

import subprocess
import sys

import pytest

from ballbot_drake.paths import REPO_ROOT as ROOT


def run_example(name, *args, timeout=600):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / name), *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_custom_controller():
    out = run_example("custom_controller.py", "--beta", "4", "--duration", "2")
    assert "balanced" in out


def test_train_sb3_td3(tmp_path):
    """On the tests' quick env (1 s episodes, one evaluation tilt, where the
    default config's evaluation runs 48 episodes of 5 s): it trains, saves and
    evaluates as with any config."""
    pytest.importorskip("stable_baselines3")
    out = run_example("train_sb3_td3.py", "--steps", "200", "--out", str(tmp_path),
                      "--config", str(ROOT / "tests" / "fixtures" / "fast_env.yaml"))
    assert "recovered" in out and (tmp_path / "td3_ballbot.zip").is_file()


def test_map_saved_policy(tmp_path, random_policy):
    import gymnasium as gym

    import ballbot_drake.gym_env  # noqa: F401

    env = gym.make("BallbotRecovery-v0")
    policy = random_policy(tmp_path / "p.pt", env, scale=0.01)
    out = run_example("map_saved_policy.py", "--policy", str(policy), "--out",
                      str(tmp_path / "map"), "--alpha-step", "180", "--beta-max", "8",
                      "--beta-step", "8", "--duration", "1", "--workers", "1")
    assert "compound" in out and (tmp_path / "map" / "comparison.png").is_file()


@pytest.mark.parametrize("name, step", [("reference_step.yaml", 0.0005),
                                        ("old_model_5ms.yaml", 0.005)])
def test_time_step_configs_load(name, step):
    from ballbot_drake.params import load_config

    config = load_config(ROOT / "examples" / name)
    assert config.contact.time_step == step  # load_config checks the rest


def test_make_figures_refuses_a_folder_without_a_comparison(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "docs" / "make_figures.py"),
                           "--compare", str(tmp_path), "--alpha", "210", "--beta", "14"],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2 and "no comparison.json" in proc.stderr
