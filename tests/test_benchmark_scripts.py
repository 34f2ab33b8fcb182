"""The helpers of the benchmark scripts that turn tables into figures."""

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def script(name):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_robustness_rows_read_back_from_the_table_they_printed():
    table = """Some text | with a bar.

| perturbation | value | lqr | library |
|---|---|---|---|
| body_mass | 0.7 | 3/15 | 15/15 |
| delay | 0.01 s | 7/15 | 15/15 |
| tilt_noise | 0.25 deg (sigma) | 7/15 | 14/15 |
| push | 6 N s | 2/5 | 5/5 |

| another | table |
|---|---|
| a | 1/2 |
"""
    rows = script("robustness_table").rows_from_markdown(table)
    got = {(r["controller"], r["perturbation"], r["value"], r["unit"]): r["recovered"]
           for r in rows}
    assert got == {
        ("lqr", "body_mass", 0.7, "factor"): 3, ("library", "body_mass", 0.7, "factor"): 15,
        ("lqr", "delay", 0.01, "s"): 7, ("library", "delay", 0.01, "s"): 15,
        ("lqr", "tilt_noise", 0.25, "deg (sigma)"): 7,
        ("library", "tilt_noise", 0.25, "deg (sigma)"): 14,
        ("lqr", "push", 6.0, "N s"): 2, ("library", "push", 6.0, "N s"): 5,
    }
    assert all(r["recovered_fraction"] == r["recovered"] / r["trials"] for r in rows)


def test_the_limits_validation_grid_folds_into_four_orbits_of_six(config):
    se = script("sample_efficiency")
    reps = se.representatives(config)
    assert len(reps) == 4 and set(reps.values()) == {6}
    # The bound's estimate counts cells at or below the lower neighbour's bound.
    assert 0 < se.bound_cells([10.5]) == 24
    assert se.bound_cells([30.5]) == 0
