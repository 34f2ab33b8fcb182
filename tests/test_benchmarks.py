"""The benchmarks' training configurations still load: they override the
shipped configs, whose options change (paper.yaml's wedge_blend, which the
speed options refuse, once broke train_speed.py before it timed anything)."""

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("fast", [False, True])
def test_train_speed_configs_load(fast):
    config = _load("train_speed").ours_config(3000, 500, fast)
    assert config.ddpg.explicit_backward is fast and config.train.async_env is fast
    assert not config.ddpg.wedge_blend and not config.ddpg.layer_norm


@pytest.mark.parametrize("workers", [0, 1, 2])
def test_train_workers_configs_load(workers):
    config = _load("train_workers").workers_config(500, 2500, workers, 0.5)
    assert config.train.env_workers == workers
    assert config.train.async_env is (workers == 0)


def test_sim_speed_alternatives_are_valid_configs():
    from ballbot_drake.params import load_config, validate

    for label, change, _ in _load("sim_speed").ALTERNATIVES:
        config = load_config()
        change(config)
        validate(config)
        assert config != load_config(), label
