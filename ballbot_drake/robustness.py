"""The controllers off nominal: one perturbation of the robot at a time.

RealAIGym's protocol: the controller keeps its nominal model (the LQR, the
MPC and the policy read the nominal config), the simulated robot changes
(``config.truth``, ``params.TruthParams``) one parameter at a time over a
range, and the score is the share of trials passed.  Trials: a fixed set
of initial tilts near the nominal edges, in the five directions that the
robot's three-fold and mirror symmetry makes distinct (toward a wheel at
90, away from one at 150, and between), or, for ``push``, a push at rest
toward each of those directions.

Each (perturbation, value) is one resumable run of the maps' episodes on
the cell runner (``cells.run_resumable``: process pool or Ray), written to
``out_dir/<controller>/<name>/<value>/cells.jsonl``.
"""

import copy
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cells import run_resumable
from .controllers import Controller
from .maps import Grid, MapError, episode_task, make_spec
from .params import Config, validate

DIRECTIONS = (90.0, 105.0, 120.0, 135.0, 150.0)  # deg: the distinct directions
EDGE_BETAS = (9.0, 11.0, 13.0)  # deg: around the LQR's nominal edge (9-13)
PUSH_TIME_S = 0.5
DURATION_S = 4.0


@dataclass(frozen=True)
class Perturbation:
    field: str  # in config.truth
    values: tuple  # the default range
    unit: str
    to_field: object = None  # value -> field value (default: as is)


PERTURBATIONS = {
    "body_mass": Perturbation("body_mass", (0.7, 0.85, 1.0, 1.15, 1.3), "factor"),
    "com_height": Perturbation("com_height", (0.7, 0.85, 1.0, 1.15, 1.3), "factor"),
    "ball_mass": Perturbation("ball_mass", (0.5, 0.75, 1.0, 1.5, 2.0), "factor"),
    "body_inertia": Perturbation("body_inertia", (0.5, 0.75, 1.0, 1.5, 2.0), "factor"),
    "floor_friction": Perturbation("floor_friction", (0.25, 0.5, 0.75, 1.0), "factor"),
    # Not below 0.6: Drake combines the ball's friction with the floor's and
    # the rollers' by 2ab/(a+b), and the model gives the ball the rollers' own
    # (model.py), so the floor's 0.9 needs a ball friction above 0.45.
    "roller_friction": Perturbation("roller_friction", (0.6, 0.75, 0.9, 1.0), "factor"),
    "current_limit": Perturbation("current_limit", (0.5, 0.75, 1.0, 1.25), "factor"),
    "tilt_noise": Perturbation("tilt_noise_deg", (0.0, 0.1, 0.25, 0.5, 1.0), "deg (sigma)"),
    "delay": Perturbation("delay_steps", (0.0, 0.01, 0.02, 0.04), "s"),
    "push": Perturbation("push_impulse", (0.0, 2.0, 4.0, 6.0, 8.0), "N s"),
}


class RobustnessError(MapError):
    """A bad perturbation name or value (exit 2 in the CLI)."""


def perturbed(config: Config, name: str, value: float) -> Config:
    """``config`` with the simulated robot perturbed (the nominal sections
    untouched)."""
    if name not in PERTURBATIONS:
        raise RobustnessError(f"unknown perturbation {name!r}: choose one of "
                              f"{', '.join(PERTURBATIONS)}")
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise RobustnessError(f"{name}: values must be finite numbers, got {value!r}")
    p = PERTURBATIONS[name]
    out = copy.deepcopy(config)
    t = out.truth
    if name == "delay":
        if value < 0:
            raise RobustnessError(f"delay must be non-negative, got {value:g} s")
        steps = value / config.contact.time_step
        if abs(steps - round(steps)) > 1e-6:
            raise RobustnessError(f"delay must be a whole number of plant steps "
                                  f"({config.contact.time_step:g} s), got {value:g} s")
        t.delay_steps = int(round(steps))
    elif p.unit == "factor":
        if value <= 0:
            raise RobustnessError(f"{name} is a factor on the nominal value and must be "
                                  f"positive, got {value:g}")
        setattr(t, p.field, float(value))
    else:
        if value < 0:
            raise RobustnessError(f"{name} must be non-negative, got {value:g} {p.unit}")
        setattr(t, p.field, float(value))
        if name == "push":
            t.push_time_s = PUSH_TIME_S
            t.push_along_alpha = True
    try:
        return validate(out)
    except ValueError as err:
        raise RobustnessError(f"{name} = {value:g}: {err}") from None


def trials(name: str) -> list[tuple[float, float]]:
    """(alpha, beta) of each trial: edge tilts, or pushes from upright."""
    if name == "push":
        return [(a, 0.0) for a in DIRECTIONS]
    return [(a, b) for a in DIRECTIONS for b in EDGE_BETAS]


def _value_folder(value: float) -> str:
    return f"{value:g}".replace("-", "m")


def run_perturbation(config: Config, controller: "str | Controller", policy_path, name: str,
                     values, out_dir, *, workers=None, backend="process", ray_address=None,
                     progress=True, label: str | None = None) -> list[dict]:
    """One row per value: recovered trials and their fraction; ``label``
    names the controller in the rows and folders (default: ``controller``)."""
    label = label or (controller if isinstance(controller, str) else controller.name)
    rows = []
    for value in values:
        cfg = perturbed(config, name, value)
        spec = make_spec(cfg, controller, _GRID, DURATION_S, policy_path)
        # A folder of another configuration, controller or policy is refused
        # (as for the maps), not mixed in.
        run = run_resumable(Path(out_dir) / label / name / _value_folder(value),
                            spec.manifest(), trials(name),
                            episode_task(cfg, spec.worker_controller, spec.policy_path),
                            cell_args=(DURATION_S,), workers=workers, backend=backend,
                            ray_address=ray_address, progress=progress,
                            desc=f"{label} {name} {value:g}")
        outcomes = [run.rows[c]["outcome"] == "recovered" for c in trials(name)]
        rows.append({"perturbation": name, "value": float(value),
                     "unit": PERTURBATIONS[name].unit, "controller": label,
                     "trials": len(outcomes), "recovered": int(sum(outcomes)),
                     "recovered_fraction": float(np.mean(outcomes))})
    return rows


def summary_score(rows: list[dict]) -> dict:
    """Per perturbation, the mean recovered fraction over its values; and
    their mean (one number per controller)."""
    by = {}
    for r in rows:
        by.setdefault((r["controller"], r["perturbation"]), []).append(r["recovered_fraction"])
    per = {f"{c}/{p}": float(np.mean(v)) for (c, p), v in by.items()}
    controllers = sorted({c for c, _ in by})
    overall = {c: float(np.mean([v for (cc, _), vs in by.items() if cc == c for v in vs]))
               for c in controllers}
    return {"per_perturbation": per, "overall": overall}


# The map spec's grid (in the manifest; the trials are listed, not taken from it).
_GRID = Grid(15.0, 12.0, 2.0)


def load_rows(out_dir) -> list[dict]:
    """Every row already computed under out_dir (any controller)."""
    path = Path(out_dir) / "robustness.json"
    if not path.is_file():
        return []
    return json.loads(path.read_text())["rows"]


def merge_rows(old: list[dict], new: list[dict]) -> list[dict]:
    key = lambda r: (r["controller"], r["perturbation"], r["value"])  # noqa: E731
    merged = {key(r): r for r in old}
    merged.update({key(r): r for r in new})
    return sorted(merged.values(), key=key)
