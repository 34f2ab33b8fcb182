"""Domain randomisation in training (training/ballbot.py)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballbot_drake.training.ballbot import (
    DomainRandomization,
    RandomizedEnv,
    draw_truths,
    variant_config,
)


def _ranges(**kw):
    dr = DomainRandomization(variants=16, seed=3, body_mass=[0.8, 1.2], com_height=[0.9, 1.1],
                             floor_friction=[0.7, 1.2], tilt_noise_deg=[0.0, 0.3],
                             delay_steps=[0, 2])
    for k, v in kw.items():
        setattr(dr, k, v)
    return dr


def test_draws_stay_in_their_ranges_and_repeat_from_the_seed():
    dr = _ranges()
    draws = draw_truths(dr)
    assert len(draws) == 16 and draws == draw_truths(dr)
    assert draws != draw_truths(_ranges(seed=4))
    for d in draws:
        assert 0.8 <= d["body_mass"] <= 1.2 and 0.9 <= d["com_height"] <= 1.1
        assert 0.7 <= d["floor_friction"] <= 1.2 and 0.0 <= d["tilt_noise_deg"] <= 0.3
        assert d["delay_steps"] in (0, 1, 2)
        assert d["roller_friction"] == 1.0  # a range of one value stays put
    masses = [d["body_mass"] for d in draws]
    assert max(masses) - min(masses) > 0.2  # they do spread


def test_variants_change_the_robot_not_the_controller(config):
    from ballbot_drake.control import design_lqr

    draw = draw_truths(_ranges())[0]
    variant = variant_config(config, draw)
    assert variant.truth.body_mass == draw["body_mass"]
    assert variant.robot == config.robot  # the model is untouched
    np.testing.assert_array_equal(design_lqr(variant).K, design_lqr(config).K)


def test_randomized_env_picks_its_robot_with_the_episode_seed():
    env = RandomizedEnv(_ranges(variants=2))
    picks = []
    for seed in (0, 1, 2, 3, 0):
        obs, _ = env.reset(seed=seed)
        picks.append(env.current)
        obs, reward, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        assert np.all(np.isfinite(obs))
    assert picks[0] == picks[-1]  # the same seed, the same robot
    assert env.envs[0].config.truth.body_mass != env.envs[1].config.truth.body_mass
    env.close()


@pytest.mark.parametrize("setting, says", [
    ("domain_randomization.body_mass=[1.2, 0.8]", "domain_randomization.body_mass"),
    ("domain_randomization.tilt_noise_deg=[-0.1, 0.2]", "domain_randomization.tilt_noise_deg"),
    ("domain_randomization.variants=-1", "domain_randomization.variants"),
])
def test_bad_ranges_exit_2_with_one_line(tmp_path, setting, says, capsys):
    """In this process (as tests/test_cli.py's bad input); the first case also
    as a process."""
    from ballbot_drake.cli import main

    config = Path(__file__).parents[1] / "training/configs/paper_dr.yaml"
    args = ["train", "--config", str(config), "--steps", "10", "--out", str(tmp_path / "run"),
            "--set", setting]
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], lines
    assert not (tmp_path / "run").exists()
    if setting.startswith("domain_randomization.body_mass"):
        proc = subprocess.run([sys.executable, "-m", "ballbot_drake", *args],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and says in lines[0], proc.stderr
