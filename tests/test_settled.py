"""Episodes that stop when their outcome is known (ballbot_drake/settled.py):
the stop region lies well inside the region of attraction that Drake's
RegionOfAttraction certifies for the LQR on the design model, the 3-D robot
started on its boundary stays inside the certified one and comes to rest,
and map cells near the recovery edges come out as with full-length episodes."""

import math

import numpy as np
import pytest

from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.params import load_config
from ballbot_drake.paths import DEFAULT_POLICY
from ballbot_drake.recovery import EpisodeRunner
from ballbot_drake.settled import certified_level, settled_region


@pytest.fixture(scope="module")
def region():
    return settled_region(load_config())


@pytest.fixture(scope="module")
def certified():
    """The level Drake's RegionOfAttraction certifies (a sum-of-squares
    search, about 3 s): found once for this module's tests."""
    return certified_level(load_config())


# The two tests of the certified level share it: under `pytest -n 2 --dist
# loadgroup` (make test) they run on the same worker.
@pytest.mark.xdist_group("certified_level")
def test_the_stop_region_lies_well_inside_the_certified_one(region, certified):
    assert region.max_tilt_deg == pytest.approx(load_config().episode.settled_tilt_deg)
    assert certified > 4 * region.level, (certified, region.level)


def test_no_stop_region_for_a_perturbed_robot():
    config = load_config()
    config.truth.delay_steps = 2
    assert settled_region(config) is None
    config = load_config()
    config.episode.settled_tilt_deg = 0.0
    assert settled_region(config) is None


@pytest.mark.xdist_group("certified_level")
def test_the_robot_started_on_its_boundary_stays_in_the_certified_region(region, certified):
    """From rest on the stop region's boundary (the body tilted, the ball at
    the origin) in directions toward, away from and between the wheels."""
    config = load_config()
    beta = math.degrees(math.sqrt(region.level / region.S[1, 1]))
    runner = EpisodeRunner(config, "lqr")
    for alpha in (90.0, 120.0, 150.0):
        result = runner.run(alpha, beta, 2.0)
        x = runner._loggers["state"].FindLog(runner.context).data()
        V = np.array([region.value(x[:, k]) for k in range(x.shape[1])])
        assert V[0] == pytest.approx(region.level, rel=1e-6)
        assert result.recovered and V.max() < certified, (alpha, V.max() / region.level)
        assert V[-1] < 0.01 * region.level


# The last tilt each controller recovers from and the first it falls from,
# toward (90), between (120) and away from (150) the wheels: the report grid's
# edges (docs/results.md).
# Plus one tilt well inside, from which each settles within the episode
# (from the edge the compound controller is still moving at 5 s, and its
# episodes run their full length).
EDGE_CELLS = {"lqr": [(90.0, 8.0), (90.0, 13.0), (90.0, 14.0), (120.0, 10.0), (120.0, 11.0),
                      (150.0, 13.0), (150.0, 14.0)],
              "compound": [(90.0, 8.0), (90.0, 15.0), (90.0, 16.0), (120.0, 13.0),
                           (120.0, 14.0), (150.0, 15.0), (150.0, 16.0)]}


@pytest.mark.parametrize("controller", ["lqr", "compound"])
def test_stopped_episodes_give_the_full_length_outcomes_at_the_edge(controller):
    config = load_config()
    policy = DEFAULT_POLICY if controller == "compound" else None
    runner = EpisodeRunner(config, controller, policy, log=False)
    outcomes, stops = {}, []
    for stop in (False, True):
        for a, b in EDGE_CELLS[controller]:
            result = runner.run(a, b, stop_when_settled=stop)
            outcomes[(stop, a, b)] = (result.recovered, result.fell)
            if result.settled_at_s is not None:
                stops.append(result.settled_at_s)
    full = [outcomes[(False, a, b)] for a, b in EDGE_CELLS[controller]]
    assert [outcomes[(True, a, b)] for a, b in EDGE_CELLS[controller]] == full
    assert any(r for r, _ in full) and any(f for _, f in full)  # both sides of the edge
    assert stops and min(stops) < 4.5  # a recovery stopped early


def test_a_map_stops_its_recoveries_and_keeps_its_summary(tmp_path):
    config = load_config()
    result = run_map(config, make_spec(config, "lqr", Grid(180.0, 6.0, 3.0), 5.0),
                     tmp_path, workers=1, progress=False)
    assert all(c.recovered for c in result.cells)
    # stopped early; the settle time is known where beta was below the settle angle then
    assert all(c.final_tilt_deg < config.episode.settled_tilt_deg for c in result.cells)
    assert any(c.settle_time_s is not None for c in result.cells)
