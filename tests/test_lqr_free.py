"""The LQR with the ball's position free ("lqr_free", controllers/lqr_free.py):
it recovers where the LQR falls, alike in directions equal under the robot's
symmetry, comes to rest like the LQR, and runs its episodes to the end."""

import numpy as np

from ballbot_drake.params import load_config
from ballbot_drake.recovery import EpisodeRunner


def test_recovers_where_the_lqr_falls_alike_under_the_symmetry_and_comes_to_rest(runner, at_rest):
    """16 deg toward a wheel (the LQR's edge there is 13, lqr_free's 17 on the
    report grid): recovered, toward each wheel alike; the LQR falls.  From 10
    s to 30 s the tilt stays below 0.3 deg and the ball ends below 0.03 m/s
    in the world (the goal of the rest test, as the LQR's)."""
    assert runner("lqr").run(90.0, 16.0, 2.0).fell
    free = EpisodeRunner(load_config(), "lqr_free")
    peaks = []
    for alpha in (210.0, 330.0):
        result = free.run(alpha, 16.0, 3.0, stop_when_settled=True)
        assert result.recovered and result.settled_at_s is None  # no early stop
        peaks.append(result.max_tilt_deg)
    result = free.run(90.0, 16.0, 30.0)
    assert result.recovered, result.summary()
    assert np.allclose(peaks, result.max_tilt_deg, atol=1e-6), (peaks, result.max_tilt_deg)
    at_rest(free, result)
