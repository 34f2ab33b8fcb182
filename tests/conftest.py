"""Shared fixtures: the default configuration and cached episode runners.

Building a closed-loop diagram and settling the robot takes about a second,
so tests share one runner per (controller, time step).
"""

import logging

import pytest

from ballbot_drake.params import Config, load_config

logging.getLogger("drake").setLevel(logging.WARNING)

_RUNNERS = {}

# Under pytest-xdist (make test: -n 2 --dist loadgroup) these long tests start
# first, so that the run does not end with one worker busy on one of them
# while the other waits (after the xdist_group marks' groups, which loadgroup
# hands out first).  None uses a module-scoped fixture, so moving them costs no
# fixture a second build.  In one process the files' own order is kept.  A
# name that no longer exists is simply not found.
LONG_FIRST = (
    "tests/test_training_loop.py::test_async_env_run_resumes_exactly_and_learns_from_the_same_data",
    "tests/test_examples.py::test_train_sb3_td3",
    "tests/test_truth.py::test_robustness_rows",
    "tests/test_settled.py::test_stopped_episodes_give_the_full_length_outcomes_at_the_edge",
    "tests/test_maps.py::test_symmetry_fold_agrees_with_every_direction_at_the_edge",
    "tests/test_training_loop.py::test_short_pendulum_run_clearly_improves_on_the_untrained_actor",
    "tests/test_workers.py::test_randomised_ballbot_on_two_workers",
    "tests/test_allocator.py::test_the_simulation_is_bit_for_bit_the_same_with_tcmalloc",
    "tests/test_training_loop.py::test_short_ballbot_run_checkpoints_and_resumes_exactly",
    "tests/test_cli.py::test_demo_end_to_end_on_a_tiny_grid",
    "tests/test_mpc.py::test_mpc_recovers_small_tilts_in_12_directions",
    "tests/test_map_task.py::test_map_task_with_curriculum_resumes_exactly",
    "tests/test_map_task.py::test_curriculum_on_env_workers_draws_the_same_starts",
    "tests/test_bound.py::test_symmetric_directions_agree_near_the_edge",
    "tests/test_bound.py::test_a_recovery_from_14_degrees_toward_a_wheel_is_found",
    "tests/test_bound.py::test_bound_program_feasible_small_infeasible_far_beyond",
    "tests/test_examples.py::test_map_saved_policy",
)


def pytest_collection_modifyitems(config, items):
    if not hasattr(config, "workerinput"):  # not an xdist worker
        return
    rank = {name: i for i, name in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("[")[0], len(rank)))


@pytest.fixture(scope="session")
def config() -> Config:
    return load_config()


def runner_for(controller: str, time_step: float | None = None, policy=None):
    """A cached EpisodeRunner for the default config (optionally another step)."""
    from ballbot_drake.recovery import EpisodeRunner

    key = (controller, time_step, policy)  # the key keeps the policy alive
    if key not in _RUNNERS:
        cfg = load_config()
        if time_step is not None:
            cfg.contact.time_step = time_step
        _RUNNERS[key] = EpisodeRunner(cfg, controller, policy)
    return _RUNNERS[key]


@pytest.fixture(scope="session")
def runner():
    """runner(controller, time_step=None): a shared EpisodeRunner."""
    return runner_for


def make_random_policy(path, env, scale=0.3, seed=0, obs_dim=7):
    """An untrained actor saved as a policy file; its output layer is scaled
    up from the tiny initialisation so that it acts."""
    import torch

    from ballbot_drake.networks import Actor
    from ballbot_drake.policy_file import save_policy

    torch.manual_seed(seed)
    actor = Actor(obs_dim, 2, (64, 64), True, 5.0)
    with torch.no_grad():
        actor.out.weight.mul_(scale / 3e-3)
    save_policy(path, actor, env, {"note": "random, for tests"})
    return path


@pytest.fixture(scope="session")
def random_policy():
    """random_policy(path, env, scale=..., seed=..., obs_dim=...) -> path."""
    return make_random_policy


def assert_at_rest(runner, result, tilt_deg=0.3, speed=0.03, after_s=10.0):
    """The rest test's goal after ``runner``'s last episode (``result``): the
    tilt at most ``tilt_deg`` from ``after_s`` on and the ball at most
    ``speed`` m/s in the world at the end (read from the plant: the heading
    frame turns with the body, which spins slowly at rest)."""
    import numpy as np

    traj = result.trajectory
    assert np.degrees(traj.beta[traj.time >= after_s]).max() <= tilt_deg
    plant = runner.handles.model.plant
    context = plant.GetMyContextFromRoot(runner.context)
    v = plant.EvalBodySpatialVelocityInWorld(context, runner.handles.model.ball)
    assert np.hypot(*v.translational()[:2]) <= speed


@pytest.fixture(scope="session")
def at_rest():
    """at_rest(runner, result, ...): ``assert_at_rest``."""
    return assert_at_rest
