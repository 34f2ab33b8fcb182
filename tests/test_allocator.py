"""A faster malloc for the env's process: found, preloaded, the same results."""

import ctypes.util
import os
import subprocess
import sys

import numpy as np
import pytest

from ballbot_drake import allocator
from ballbot_drake.allocator import find_library, preloaded
from ballbot_drake.training.config import load_training_config
from ballbot_drake.training.remote_env import SubprocessEnv
from ballbot_drake.typed_yaml import ConfigError

needs_tcmalloc = pytest.mark.skipif(
    find_library("tcmalloc") is None,
    reason="tcmalloc not installed (apt-get install libtcmalloc-minimal4; .ci/run does)")

PRINT_LOADED = "from ballbot_drake.allocator import loaded; print(loaded())"


def child_allocator() -> str:
    return subprocess.run([sys.executable, "-c", PRINT_LOADED], check=True,
                          capture_output=True, text=True).stdout.strip()


def test_unknown_allocator_is_refused():
    with pytest.raises(ValueError, match="unknown allocator 'tcmaloc'.*system, tcmalloc"):
        find_library("tcmaloc")
    with pytest.raises(ValueError, match="unknown allocator"):
        SubprocessEnv("Pendulum-v1", allocator="mimalloc")


def test_system_changes_nothing():
    before = os.environ.get("LD_PRELOAD")
    with preloaded("system") as lib:
        assert lib is None and os.environ.get("LD_PRELOAD") == before


def test_a_missing_library_warns_and_falls_back(monkeypatch):
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    before = os.environ.get("LD_PRELOAD")
    with pytest.warns(RuntimeWarning, match="'jemalloc' not found.*libjemalloc2"):
        with preloaded("jemalloc") as lib:
            assert lib is None and os.environ.get("LD_PRELOAD") == before


def test_the_environment_is_restored_when_the_body_raises(monkeypatch):
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: "libfake_tcmalloc.so")
    monkeypatch.delenv("LD_PRELOAD", raising=False)
    with pytest.raises(KeyError):
        with preloaded("tcmalloc") as lib:
            assert os.environ["LD_PRELOAD"] == lib == "libfake_tcmalloc.so"
            raise KeyError("boom")
    assert "LD_PRELOAD" not in os.environ  # unset before: unset after
    monkeypatch.setenv("LD_PRELOAD", "libother.so")
    with preloaded("tcmalloc"):
        assert os.environ["LD_PRELOAD"] == "libfake_tcmalloc.so:libother.so"
    assert os.environ["LD_PRELOAD"] == "libother.so"


@needs_tcmalloc
def test_children_started_inside_preload_it_and_the_environment_is_restored(monkeypatch):
    monkeypatch.setenv("LD_PRELOAD", "")  # set but empty: restored as it was
    with preloaded("tcmalloc") as lib:
        assert os.environ["LD_PRELOAD"] == lib
        assert child_allocator() == "tcmalloc"
    assert os.environ["LD_PRELOAD"] == ""
    assert child_allocator() == "system"


@needs_tcmalloc
def test_the_simulation_is_bit_for_bit_the_same_with_tcmalloc(monkeypatch):
    """An allocator does no arithmetic: a whole BallbotRecovery-v0 episode
    under noisy actions gives the same bits in an env process with tcmalloc
    as in one with the system's malloc.  (make test preloads tcmalloc into
    the tests themselves: the children start without it.)"""
    monkeypatch.delenv("LD_PRELOAD", raising=False)
    rng = np.random.default_rng(3)
    actions = np.clip(rng.normal(0.0, 0.3, (120, 2)), -1, 1)
    runs = {}
    for name in ("system", "tcmalloc"):
        env = SubprocessEnv("BallbotRecovery-v0", allocator=name)
        try:
            assert env.allocator == name
            obs, _ = env.reset(seed=5, options={"alpha_deg": 40.0, "beta_deg": 9.0})
            trace = [obs]
            for action in actions:
                obs, reward, terminated, truncated, _ = env.step(action)
                trace.append(np.append(obs, reward))
                if terminated or truncated:
                    break
            runs[name] = trace
        finally:
            env.close()
    assert len(runs["system"]) == len(runs["tcmalloc"]) > 50
    for a, b in zip(runs["system"], runs["tcmalloc"]):
        assert np.array_equal(a, b)


def test_the_training_option_is_checked(tmp_path):
    with pytest.raises(ConfigError, match="train.env_allocator.*one of"):
        load_training_config(None, {"train.env_allocator": "glibc", "train.async_env": True})
    with pytest.raises(ConfigError, match="train.env_allocator.*needs train.async_env"):
        load_training_config(None, {"train.env_allocator": "tcmalloc"})
    config = load_training_config(None, {"train.env_allocator": "jemalloc",
                                         "train.async_env": True})
    assert config.train.env_allocator == "jemalloc"


def test_the_allocators_module_lists_its_debian_packages():
    assert set(allocator.DEBIAN_PACKAGES) == set(allocator.ALLOCATORS) - {"system"}


@needs_tcmalloc
def test_reexec_restarts_once_with_the_allocator(monkeypatch):
    """The ballbot command's restart: a process that calls reexec_with runs
    again with tcmalloc, once (the restarted one does not restart).  Started
    without the preload make test gives the tests themselves."""
    monkeypatch.delenv("LD_PRELOAD", raising=False)
    script = ("import sys; from ballbot_drake.allocator import loaded, reexec_with; "
              "print(loaded(), flush=True); "
              "reexec_with('tcmalloc', [sys.executable, '-c', sys.argv[1], sys.argv[1]])")
    out = subprocess.run([sys.executable, "-c", script, script], check=True,
                         capture_output=True, text=True, timeout=60).stdout.split()
    assert out == ["system", "tcmalloc"]


def test_a_bad_ballbot_malloc_is_one_line_exit_2():
    env = dict(os.environ, BALLBOT_MALLOC="bogus")
    proc = subprocess.run([sys.executable, "-m", "ballbot_drake", "design"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "BALLBOT_MALLOC" in proc.stderr
