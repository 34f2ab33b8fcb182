"""Recovery-area maps: grid, summary, determinism across backends, resume."""

import json
import math

import numpy as np
import pytest

from ballbot_drake.cells import CELLS_JSONL, CellsError
from ballbot_drake.maps import (
    Grid,
    MapError,
    cell_areas,
    load_map,
    make_spec,
    orbit_representatives,
    run_map,
    summarize,
    symmetry_refusal,
)
from ballbot_drake.params import load_config

SMALL = Grid(alpha_step=120.0, beta_max=12.0, beta_step=6.0)  # 3 x 2 cells
DURATION = 2.0


def test_grid_and_areas():
    grid = Grid(30.0, 20.0, 2.5)
    assert grid.alphas[0] == 0.0 and grid.alphas[-1] == 330.0 and len(grid.alphas) == 12
    assert grid.betas == [2.5, 5, 7.5, 10, 12.5, 15, 17.5, 20]
    # The cells tile the ring from beta_step/2 to beta_max + beta_step/2.
    ring = math.pi * ((20 + 1.25) ** 2 - 1.25 ** 2)
    assert cell_areas(grid).sum() == pytest.approx(ring)


@pytest.mark.parametrize("kwargs, needle", [
    ({"alpha_step": 30, "beta_max": 20, "beta_step": 0}, "beta-step"),
    ({"alpha_step": 30, "beta_max": 20, "beta_step": -1}, "beta-step"),
    ({"alpha_step": 30, "beta_max": 61, "beta_step": 1}, "beta-max"),
    ({"alpha_step": 0, "beta_max": 20, "beta_step": 1}, "alpha-step"),
    ({"alpha_step": 30, "beta_max": 2, "beta_step": 3}, "beta-step"),
])
def test_bad_grids(kwargs, needle):
    with pytest.raises(MapError, match=needle):
        Grid(**kwargs)


def test_summary_agrees_with_cells():
    grid = Grid(90.0, 9.0, 3.0)  # 4 alphas x 3 betas
    rec = np.array([[1, 1, 0], [1, 0, 1], [0, 0, 0], [1, 1, 1]], dtype=bool)
    s = summarize(grid, rec, "lqr")
    assert s["recovered_cells"] == 7 and s["recovered_fraction"] == pytest.approx(7 / 12)
    d = math.radians(90) * 3.0
    assert s["recovered_area_deg2"] == pytest.approx(d * (3 + 6 + 3 + 9 + 3 + 6 + 9))
    assert s["max_recovered_beta_by_alpha"] == {"0": 6.0, "90": 9.0, "180": 0.0, "270": 9.0}
    assert s["recovery_edge_by_alpha"] == {"0": 6.0, "90": 3.0, "180": 0.0, "270": 9.0}


# The tests of one_worker's map run on one pytest-xdist worker (make test's
# --dist loadgroup), so that it is computed once; the group is "ray" because
# the Ray test is among them, and Ray tests run one at a time (one local Ray
# cluster on the machine at once; tests/test_workers.py's is in it too).
ONE_WORKER = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module")
def one_worker(config, tmp_path_factory):
    out = tmp_path_factory.mktemp("w1")
    spec = make_spec(config, "lqr", SMALL, DURATION)
    return run_map(config, spec, out, workers=1, progress=False), out


def cells_of(result):
    return [(c.alpha_deg, c.beta_deg, c.outcome, round(c.max_tilt_deg, 9)) for c in result.cells]


@ONE_WORKER
def test_map_files_and_figure(one_worker):
    result, out = one_worker
    for name in ("cells.csv", "cells.json", "summary.json", "recovery_map.png", CELLS_JSONL):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    rows = json.loads((out / "cells.json").read_text())
    assert summary["cells"] == len(rows) == 6
    assert summary["recovered_cells"] == sum(r["recovered"] for r in rows)
    # What the figure draws is what load_map reads back.
    again = load_map(out)
    assert np.array_equal(again.recovered_grid(), result.recovered_grid())
    # 6 degrees recovers, 12 only in the best directions: a real edge.
    assert result.recovered_grid()[:, 0].all()


@ONE_WORKER
def test_two_workers_give_the_same_cells(config, one_worker, tmp_path):
    spec = make_spec(config, "lqr", SMALL, DURATION)
    two = run_map(config, spec, tmp_path, workers=2, progress=False)
    assert cells_of(two) == cells_of(one_worker[0])


@ONE_WORKER
def test_ray_backend_gives_the_same_cells(config, one_worker, tmp_path):
    pytest.importorskip("ray")
    spec = make_spec(config, "lqr", SMALL, DURATION)
    ray_map = run_map(config, spec, tmp_path, workers=2, backend="ray", progress=False)
    assert cells_of(ray_map) == cells_of(one_worker[0])


@ONE_WORKER
def test_resume_recomputes_nothing_already_written(config, one_worker, tmp_path):
    result, out = one_worker
    spec = make_spec(config, "lqr", SMALL, DURATION)
    # A sweep killed after three cells, the last line cut short.
    lines = (out / CELLS_JSONL).read_text().splitlines()
    (tmp_path / "sweep.json").write_text(json.dumps(spec.manifest()))
    (tmp_path / CELLS_JSONL).write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])
    computed = []
    resumed = run_map(config, spec, tmp_path, workers=1, progress=False,
                      on_cell=lambda row: computed.append((row["alpha_deg"], row["beta_deg"])))
    done_before = {(json.loads(x)["alpha_deg"], json.loads(x)["beta_deg"]) for x in lines[:3]}
    assert resumed.computed == 3 and len(computed) == 3
    assert not done_before & set(computed)
    assert cells_of(resumed) == cells_of(result)
    # Running it again computes nothing.
    assert run_map(config, spec, tmp_path, workers=1, progress=False).computed == 0


@ONE_WORKER
def test_resume_refuses_another_sweep(config, one_worker):
    _, out = one_worker
    other = make_spec(config, "lqr", SMALL, DURATION + 1)
    with pytest.raises(CellsError, match="different sweep"):
        run_map(config, other, out, workers=1, progress=False)


def test_bad_sweep_requests(config, tmp_path):
    with pytest.raises(MapError, match="needs --policy"):
        make_spec(config, "compound", SMALL, DURATION)
    spec = make_spec(config, "lqr", SMALL, DURATION)
    with pytest.raises(CellsError, match="backend"):
        run_map(config, spec, tmp_path, backend="slurm", progress=False)


def test_unreachable_ray_address(config, tmp_path):
    pytest.importorskip("ray")
    spec = make_spec(config, "lqr", SMALL, DURATION)
    with pytest.raises(CellsError, match="cannot reach the Ray cluster"):
        run_map(config, spec, tmp_path, backend="ray", ray_address="127.0.0.1:1",
                workers=1, progress=False)


# --- folding a map by the robot's symmetry ---------------------------------------

def test_orbit_representatives_of_the_default_wheels():
    reps = orbit_representatives(Grid(30.0, 6.0, 6.0), [90.0, 210.0, 330.0])
    assert sorted(set(reps.values())) == [0.0, 30.0, 90.0]
    assert [a for a, r in reps.items() if r == 90.0] == [90.0, 210.0, 330.0]  # the wheels
    assert sorted(a for a, r in reps.items() if r == 0.0) == [0, 60, 120, 180, 240, 300]
    assert sorted(set(orbit_representatives(Grid(15.0, 6.0, 6.0), [90, 210, 330]).values())
                  ) == [0.0, 15.0, 30.0, 75.0, 90.0]
    with pytest.raises(MapError, match="alpha-step 45"):
        orbit_representatives(Grid(45.0, 6.0, 6.0), [90.0, 210.0, 330.0])


def test_symmetry_fold_agrees_with_every_direction_at_the_edge(config, tmp_path):
    """The folded map runs 3 of 12 directions; the full map runs all 12.
    At beta 12 the LQR falls toward some directions and recovers toward
    others (the edge is 10 deg at alpha 0, 60, ... and 13 deg at 30, 90, ...,
    docs/time_step.md), so a fold that mixed orbits up, or a model or
    controller that is not symmetric, would show."""
    grid = Grid(30.0, 12.0, 12.0)
    full = run_map(config, make_spec(config, "lqr", grid, 3.0), tmp_path / "full",
                   workers=2, progress=False)
    spec = make_spec(config, "lqr", grid, 3.0, symmetry=True)
    folded = run_map(config, spec, tmp_path / "folded", workers=2, progress=False)
    assert folded.computed == 3 and full.computed == 12
    outcomes = {c.alpha_deg: c.outcome for c in full.cells}
    assert len(set(outcomes.values())) > 1, outcomes  # both sides of the edge
    for a, b in zip(full.cells, folded.cells):
        assert (a.alpha_deg, a.outcome) == (b.alpha_deg, b.outcome)
        # A fall diverges, and how it ends (tilt or ball out) may differ by
        # rounding; a recovery is the same motion, moved.
        if a.recovered:
            assert a.max_tilt_deg == pytest.approx(b.max_tilt_deg, abs=1e-6)
            assert a.final_tilt_deg == pytest.approx(b.final_tilt_deg, abs=1e-4)
    assert folded.summary()["symmetry"] is True
    assert load_map(tmp_path / "folded").spec.symmetry
    assert len((tmp_path / "folded" / CELLS_JSONL).read_text().splitlines()) == 3


def test_symmetry_fold_refuses_what_is_not_symmetric(config):
    grid = Grid(30.0, 6.0, 6.0)
    for section, field, value, needle in [
            ("truth", "tilt_noise_deg", 0.1, "noise"),
            ("truth", "push_impulse", 1.0, "push"),
            ("controller", "residual_wedge_deg", None, "robot's frame"),
            ("contact", "ball_mesh_diagonal_up", False, "mesh"),
            ("robot", "wheel_azimuths_deg", [90.0, 200.0, 330.0], "120 deg apart")]:
        cfg = load_config()
        setattr(getattr(cfg, section), field, value)
        controller = "compound" if section == "controller" else "lqr"
        assert needle in (symmetry_refusal(cfg, controller) or ""), (field, value)
    assert symmetry_refusal(config, "compound") is None
    cfg = load_config()
    cfg.truth.tilt_noise_deg = 0.1
    with pytest.raises(MapError, match="--symmetry: the sensor noise"):
        make_spec(cfg, "lqr", grid, 3.0, symmetry=True)
