"""SubprocessEnv: the env in a child process."""

import os
import signal
import time

import gymnasium as gym
import numpy as np
import pytest

from ballbot_drake.training.remote_env import SubprocessEnv


def test_same_results_as_the_env_in_process():
    local = gym.make("Pendulum-v1")
    remote = SubprocessEnv("Pendulum-v1")
    try:
        assert remote.observation_space == local.observation_space
        assert remote.action_space == local.action_space
        assert remote.spec.id == "Pendulum-v1"
        a, _ = local.reset(seed=3)
        b, _ = remote.reset(seed=3)
        np.testing.assert_array_equal(a, b)
        rng = np.random.default_rng(0)
        for i in range(300):  # crosses the 200-step truncation
            action = rng.uniform(-2, 2, size=1).astype(np.float32)
            if i % 2:
                remote.step_async(action)
                got = remote.step_wait()
            else:
                got = remote.step(action)
            want = local.step(action)
            np.testing.assert_array_equal(got[0], want[0])
            assert got[1:4] == want[1:4]
            if want[2] or want[3]:
                local.reset(seed=i)
                remote.reset(seed=i)
        assert remote.get_wrapper_attr("spec").max_episode_steps == 200
        with pytest.raises(AttributeError):
            remote.get_wrapper_attr("no_such_attribute")
    finally:
        remote.close()
        local.close()
    assert remote.closed and remote._process.exitcode == 0
    remote.close()  # a second close is harmless


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs CPU affinity and two CPUs")
def test_the_child_keeps_to_its_cpu():
    cpu = max(os.sched_getaffinity(0))
    env = SubprocessEnv("Pendulum-v1", cpu=cpu)
    try:
        env.reset(seed=0)  # the child has started and pinned itself
        assert os.sched_getaffinity(env._process.pid) == {cpu}
    finally:
        env.close()
    with pytest.raises(ValueError, match="CPU 100000 is not among"):
        SubprocessEnv("Pendulum-v1", cpu=100_000)


def test_a_failing_env_is_reported():
    with pytest.raises(RuntimeError, match="environment process failed"):
        SubprocessEnv("Pendulum-v1", no_such_kwarg=1)


def test_a_dead_child_is_reported_not_waited_for():
    remote = SubprocessEnv("Pendulum-v1")
    remote.reset(seed=0)
    os.kill(remote._process.pid, signal.SIGKILL)
    remote._process.join(timeout=10)
    start = time.perf_counter()
    with pytest.raises(RuntimeError, match="died"):
        remote.step(np.zeros(1, dtype=np.float32))
    assert time.perf_counter() - start < 5.0
    remote.close()


def test_a_dropped_env_takes_its_process_with_it():
    import gc

    remote = SubprocessEnv("Pendulum-v1")
    process = remote._process
    del remote
    gc.collect()
    process.join(timeout=10)
    assert not process.is_alive()


def test_the_child_acts_like_the_agent_and_drops_acts_past_an_episode_end():
    """act_async / act_wait, as train.async_env uses them on Pendulum-v1."""
    import torch

    from ballbot_drake.actions import scale_action
    from ballbot_drake.networks import Actor
    from ballbot_drake.training.numpy_actor import numpy_actor

    torch.manual_seed(0)
    actor = numpy_actor(Actor(3, 1, (16, 16), True, None, final_layer_init=None))
    local = gym.make("Pendulum-v1")
    remote = SubprocessEnv("Pendulum-v1")
    low = local.action_space.low.astype(np.float64)
    high = local.action_space.high.astype(np.float64)
    rng = np.random.default_rng(0)
    try:
        obs, _ = local.reset(seed=5)
        remote.reset(seed=5)
        noises = {}

        def act(j):  # step j: a fixed action if j is odd, else the actor + noise
            if j % 2:
                return None, np.array([0.3]), None
            noises[j] = rng.normal(0.0, 0.5, 1)
            return (actor if j == 0 else None), None, noises[j]

        remote.act_async(*act(0))  # the actor goes with the first act only
        for i in range(200):  # Pendulum truncates at 200
            remote.act_async(*act(i + 1))  # sent before step i's result is in
            unit, got_obs, reward, terminated, truncated, _ = remote.act_wait()
            if i % 2:
                np.testing.assert_array_equal(unit, [0.3])
            else:  # the child's actor on the child's observation, plus the noise sent
                np.testing.assert_array_equal(unit, actor.act_unit(obs, noises[i]))
            want = local.step(scale_action(unit, low, high))  # as the loop steps
            np.testing.assert_array_equal(got_obs, want[0])
            assert (reward, terminated, truncated) == want[1:4]
            obs = want[0]
        assert truncated  # the act sent ahead of it was dropped by the child
        with pytest.raises(RuntimeError, match="reset first"):
            remote.act_async(None, np.array([0.0]), None)
        # Nothing left in flight: a reset and an attribute come straight back.
        a, _ = local.reset(seed=6)
        b, _ = remote.reset(seed=6)
        np.testing.assert_array_equal(a, b)
        remote.act_async(None, None, np.zeros(1))  # the kept actor acts again
        remote.act_wait()
        remote.act_async(None, None, np.zeros(1))  # in flight: no attribute now
        with pytest.raises(RuntimeError, match="in flight"):
            remote.get_wrapper_attr("max_speed")
        remote.act_wait()
        assert remote.get_wrapper_attr("max_speed") == local.unwrapped.max_speed
        remote.act_async(None, None, np.zeros(1))  # close() collects what is in flight
    finally:
        remote.close()
        local.close()
    assert remote._process.exitcode == 0


def test_an_error_answers_its_own_request_and_the_env_goes_on():
    remote = SubprocessEnv("Pendulum-v1")
    try:
        with pytest.raises(RuntimeError, match="first reset"):
            remote.act_async(None, np.array([0.0]), None)
            remote.act_wait()
        remote.reset(seed=0)
        remote.act_async(None, None, np.zeros(1))  # no actor yet
        remote.act_async(None, np.array([0.1]), None)
        with pytest.raises(RuntimeError, match="needs an actor"):
            remote.act_wait()
        unit, *_ = remote.act_wait()  # the next reply is still the next act's
        np.testing.assert_array_equal(unit, [0.1])
    finally:
        remote.close()
