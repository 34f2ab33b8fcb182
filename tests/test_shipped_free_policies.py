"""The shipped policies on the position-free LQR (controller.residual_base:
lqr_free): the library's clone (compound_library_clone.pt, ``ballbot library
clone``) and DDPG trained on from it (compound_ddpg_free.pt,
training/configs/map_task_free.yaml).  Each loads on its base, its metadata
holds the maps it claims, and it recovers where its base falls."""

import json

import pytest

from ballbot_drake.maps import file_sha256
from ballbot_drake.params import load_config
from ballbot_drake.paths import POLICIES_DIR, REPO_ROOT
from ballbot_drake.policy import load_policy
from ballbot_drake.recovery import EpisodeRunner

FREE = REPO_ROOT / "examples" / "residual_on_free_lqr.yaml"
POLICIES = ["compound_library_clone.pt", "compound_ddpg_free.pt"]


@pytest.mark.parametrize("name", POLICIES)
def test_it_loads_on_its_base_and_its_metadata_holds_its_maps(name):
    path = POLICIES_DIR / name
    meta = json.loads(path.with_suffix(".json").read_text())
    policy = load_policy(path)
    assert policy.residual_base == "lqr_free" and policy.obs_dim == 7
    for step in ("2ms", "0.5ms"):
        row = meta["report_grid"][step]
        assert row["policy_sha256"] == file_sha256(path)
        assert row["cells"] == 480 and 0 < row["recovered_cells"] <= 480
        assert row["share_of_bound"] == pytest.approx(row["area_deg2"] / meta["bound_area_deg2"])
    assert meta["report_grid"]["only_lqr_recovers"] == 0
    assert len(meta["git_commit"]) == 40


def test_the_ddpg_policy_started_from_the_clone():
    meta = json.loads((POLICIES_DIR / "compound_ddpg_free.json").read_text())
    assert meta["config"]["train"]["init_policy"].endswith("policy.pt")
    assert meta["config"]["algorithm"] == "ddpg" and meta["steps"] == 100_000
    assert meta["clone_sha256"] == file_sha256(POLICIES_DIR / "compound_library_clone.pt")


@pytest.mark.parametrize("name", POLICIES)
def test_it_recovers_where_its_base_falls(name):
    """15 deg toward 120 deg: the position-free LQR's edge there is 14, the
    clone's 16 and the DDPG policy's 17."""
    config = load_config(FREE)
    if name == POLICIES[0]:
        assert EpisodeRunner(config, "lqr_free").run(120.0, 15.0, 2.0).fell
    result = EpisodeRunner(config, "compound", load_policy(POLICIES_DIR / name)).run(
        120.0, 15.0, 3.0)
    assert result.recovered, result.summary()
