"""The shipped clone of the library controller (training/policies/
compound_library_clone.pt, ``ballbot library clone``): it loads on its base,
its metadata holds the maps it claims, and it recovers where its base, the
position-free LQR, falls."""

import json

import pytest

from ballbot_drake.maps import file_sha256
from ballbot_drake.params import load_config
from ballbot_drake.paths import POLICIES_DIR, REPO_ROOT
from ballbot_drake.policy import load_policy
from ballbot_drake.recovery import EpisodeRunner

CLONE = POLICIES_DIR / "compound_library_clone.pt"
FREE = REPO_ROOT / "examples" / "residual_on_free_lqr.yaml"


@pytest.fixture(scope="module")
def meta():
    return json.loads(CLONE.with_suffix(".json").read_text())


def test_it_loads_on_its_base_and_its_metadata_holds_its_maps(meta):
    policy = load_policy(CLONE)
    assert policy.residual_base == "lqr_free" and policy.obs_dim == 7
    assert policy.metadata["source"] == "ballbot library clone"
    for step in ("2ms", "0.5ms"):
        row = meta["report_grid"][step]
        assert row["policy_sha256"] == file_sha256(CLONE)
        assert row["cells"] == 480 and 0 < row["recovered_cells"] <= 480
        assert row["share_of_bound"] == pytest.approx(row["area_deg2"] / meta["bound_area_deg2"])
    assert len(meta["git_commit"]) == 40


def test_it_recovers_where_its_base_falls():
    """15 deg toward 120 deg: the position-free LQR's edge there is 14, the
    clone's 16 (the library's 16)."""
    config = load_config(FREE)
    assert EpisodeRunner(config, "lqr_free").run(120.0, 15.0, 2.0).fell
    result = EpisodeRunner(config, "compound", load_policy(CLONE)).run(120.0, 15.0, 3.0)
    assert result.recovered, result.summary()
