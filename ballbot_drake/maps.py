"""Recovery-area maps: one episode per initial tilt (alpha, beta) on a grid.

``run_map`` runs the cells of a grid on the resumable cell runner
(``cells.run_resumable``: a local process pool or Ray actors, each finished
cell appended to ``cells.jsonl`` as it arrives, so an interrupted map
resumes without recomputing them), and writes ``cells.csv``,
``cells.json``, ``summary.json`` and the polar figure.

Every episode is deterministic in (configuration, controller, policy,
alpha, beta, duration), so results do not depend on the backend or the
number of workers.
"""

import csv
import hashlib
import io
import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed

from . import controllers
from .cells import MANIFEST, CellsError, CellTask, run_resumable
from .controllers import Controller, ControllerError
from .params import Config, dump_config
from .recovery import MAX_BETA_DEG, EpisodeRunner
from .robot import symmetry_refusal as robot_symmetry_refusal
from .symmetry import direction_orbit, plant_symmetry_refusal


class MapError(CellsError):
    """A map that cannot run as asked (bad grid, controller, policy, ...)."""


@dataclass(frozen=True)
class Grid:
    alpha_step: float
    beta_max: float
    beta_step: float

    def __post_init__(self):
        for name in ("alpha_step", "beta_max", "beta_step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise MapError(f"{name.replace('_', '-')} must be a positive number, "
                                 f"got {value}")
        if self.alpha_step > 360:
            raise MapError(f"alpha-step must be at most 360, got {self.alpha_step:g}")
        if self.beta_max > MAX_BETA_DEG:
            raise MapError(f"beta-max must be at most {MAX_BETA_DEG:g} degrees, got "
                             f"{self.beta_max:g}")
        if self.beta_step > self.beta_max:
            raise MapError(f"beta-step ({self.beta_step:g}) exceeds beta-max "
                             f"({self.beta_max:g})")

    @property
    def alphas(self) -> list[float]:
        n = int(math.floor(360.0 / self.alpha_step + 1e-9))
        return [round(i * self.alpha_step, 9) for i in range(n) if i * self.alpha_step < 360]

    @property
    def betas(self) -> list[float]:
        n = int(math.floor(self.beta_max / self.beta_step + 1e-9))
        return [round((i + 1) * self.beta_step, 9) for i in range(n)]

    def cells(self) -> list[tuple[float, float]]:
        return [(a, b) for a in self.alphas for b in self.betas]


@dataclass
class CellResult:
    alpha_deg: float
    beta_deg: float
    outcome: str  # "recovered", "fell" or "not_settled"
    fall_reason: str | None
    fall_time_s: float | None
    max_tilt_deg: float
    final_tilt_deg: float
    settle_time_s: float | None

    @property
    def recovered(self) -> bool:
        return self.outcome == "recovered"


def cell_from_episode(result) -> CellResult:
    outcome = "recovered" if result.recovered else ("fell" if result.fell else "not_settled")
    return CellResult(result.alpha_deg, result.beta_deg, outcome, result.fall_reason,
                      result.fall_time_s, result.max_tilt_deg, result.final_tilt_deg,
                      result.settle_time_s)


# --- the work in one worker -----------------------------------------------------

_WORKER = {}


def init_worker(config_yaml: str, controller: "str | Controller", policy_path: str | None,
                one_thread: bool = True) -> None:
    """Builds the worker's EpisodeRunner (about a second), which ``run_cell``
    uses.  ``controller``: a registered name, or a ``Controller`` (pickled
    to a worker process, which imports the module that defines it, so a
    controller registered anywhere runs there too).  ``one_thread``: a
    worker process keeps to one core (not set when the cells run in the
    caller's own process)."""
    if one_thread:  # torch reads it when first imported
        os.environ.setdefault("OMP_NUM_THREADS", "1")
    config = yaml_load_typed(schema=Config, data=config_yaml)
    policy = None
    if policy_path is not None:
        import torch  # 1.8 s to import: only for a policy

        if one_thread:
            torch.set_num_threads(1)
        from .policy import load_policy

        policy = load_policy(policy_path)
    _WORKER["runner"] = EpisodeRunner(config, controller, policy)


def run_cell(args: tuple[float, float, float]) -> dict:
    """The row of the episode from tilt (alpha, beta) lasting duration s
    (``args``), on the worker's runner (``init_worker``); a recovery stops
    once its outcome is known (``EpisodeRunner.run``'s ``stop_when_settled``,
    ``episode.settled_tilt_deg``)."""
    alpha, beta, duration = args
    result = _WORKER["runner"].run(alpha, beta, duration, stop_when_settled=True)
    return asdict(cell_from_episode(result))


def cell_key(row: dict) -> tuple[float, float]:
    """The cell (alpha, beta) of a row."""
    return float(row["alpha_deg"]), float(row["beta_deg"])


def episode_task(config: Config, controller: "str | Controller",
                 policy_path: str | None) -> CellTask:
    """The cell runner's task for episodes of ``controller`` on ``config``:
    each cell (alpha, beta) run as ``run_cell((alpha, beta, duration))``."""
    return CellTask(init_worker, (dump_config(config), controller, policy_path), run_cell,
                    cell_key)


# --- the map ---------------------------------------------------------------------

@dataclass
class MapSpec:
    controller: str
    grid: Grid
    duration_s: float
    policy_path: str | None = None
    policy_sha256: str | None = None
    config_sha256: str = ""
    extra: dict = field(default_factory=dict)
    # Run one direction of each orbit of the robot's symmetry group and give
    # its outcomes to the others (``orbit_representatives``).
    symmetry: bool = False
    # The controller itself when it was given as one (its options), else
    # None: the workers build it from its name.  Not in the manifest.
    component: Controller | None = None

    @property
    def worker_controller(self) -> "str | Controller":
        """What the workers build the controller from (``init_worker``)."""
        return self.component if self.component is not None else self.controller

    def manifest(self) -> dict:
        manifest = {
            "controller": self.controller,
            "alpha_step": self.grid.alpha_step,
            "beta_max": self.grid.beta_max,
            "beta_step": self.grid.beta_step,
            "duration_s": self.duration_s,
            "policy_sha256": self.policy_sha256,
            "config_sha256": self.config_sha256,
        }
        if self.symmetry:
            manifest["symmetry"] = True
        return manifest


def file_sha256(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def symmetry_refusal(config: Config, controller: "str | Controller") -> str | None:
    """Why a map of ``controller`` on ``config`` may not be folded by the
    robot's symmetry (None when it may).  The closed loop has the dihedral
    symmetry of three wheels 120 degrees apart when each of its parts has it,
    and each part says why its own does not: the plant
    (``symmetry.plant_symmetry_refusal``), the controller
    (``Controller.symmetry_refusal``) and the simulated robot's departures
    from the model (``robot.symmetry_refusal``), in that order."""
    return (plant_symmetry_refusal(config)
            or controllers.make(controller).symmetry_refusal(config)
            or robot_symmetry_refusal(config.truth))


def orbit_representatives(grid: Grid, wheel_azimuths_deg) -> dict[float, float]:
    """For each of the grid's directions, the first direction of its orbit
    under the robot's symmetry group (``symmetry.direction_orbit``);
    a ``MapError`` when the grid's directions are not closed under it."""
    alphas = grid.alphas

    def find(a: float) -> float | None:
        return next((b for b in alphas if abs((a - b + 180.0) % 360.0 - 180.0) < 1e-6), None)

    reps: dict[float, float] = {}
    for alpha in alphas:
        if alpha in reps:
            continue
        images = [find(a) for a in direction_orbit(alpha, wheel_azimuths_deg)]
        if any(b is None for b in images):
            raise MapError(f"--symmetry needs directions that the robot's symmetry maps "
                             f"onto each other; those of alpha-step {grid.alpha_step:g} "
                             "are not (with the default wheels 30, 15 or 10 are)")
        for b in images:
            reps.setdefault(b, alpha)
    return reps


def make_spec(config: Config, controller: "str | Controller", grid: Grid, duration_s: float,
              policy_path=None, *, symmetry: bool = False) -> MapSpec:
    """The map of ``controller`` (a registered name, with ``policy_path`` for a
    controller that takes a policy, or a ``Controller``) on ``grid``; every
    input checked here, before anything runs (``MapError``)."""
    try:
        component = controllers.make(controller)
    except ControllerError as err:
        raise MapError(str(err)) from None
    name = component.name
    if component.needs_policy and policy_path is None:
        raise MapError(f"a {name} map needs --policy (a trained policy file)")
    if not component.takes_policy and policy_path is not None:
        takers = [n for n in controllers.names() if controllers.get(n).takes_policy]
        raise MapError(f"--policy is only used with --controller {' or '.join(takers)}")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise MapError(f"duration must be positive, got {duration_s}")
    sha = None
    if policy_path is not None:
        if not Path(policy_path).is_file():
            raise MapError(f"policy file not found: {policy_path}")
        from .policy import load_policy  # torch: only for a policy

        load_policy(policy_path)  # a corrupt file fails here, before any worker starts
        sha = file_sha256(policy_path)
    if symmetry:
        reason = symmetry_refusal(config, component)
        if reason is not None:
            raise MapError(f"--symmetry: {reason}; map every direction instead")
        orbit_representatives(grid, config.robot.wheel_azimuths_deg)
    config_sha = hashlib.sha256(dump_config(config).encode()).hexdigest()
    return MapSpec(name, grid, float(duration_s),
                   None if policy_path is None else str(Path(policy_path).resolve()),
                   sha, config_sha, symmetry=bool(symmetry),
                   component=controller if isinstance(controller, Controller) else None)


def run_map(config: Config, spec: MapSpec, out_dir, *, workers: int | None = None,
            backend: str = "process", ray_address: str | None = None,
            progress: bool = True,
            on_cell: Callable[[dict], None] | None = None) -> "MapResult":
    """Runs every cell not yet in out_dir/cells.jsonl and writes the map.
    With ``spec.symmetry`` only one direction of each orbit runs, and the
    other directions take its rows."""
    cells = spec.grid.cells()
    source = {c: c for c in cells}  # the cell whose episode stands for c
    if spec.symmetry:
        reps = orbit_representatives(spec.grid, config.robot.wheel_azimuths_deg)
        source = {(a, b): (reps[a], b) for a, b in cells}
    needed = list(dict.fromkeys(source.values()))
    run = run_resumable(out_dir, spec.manifest(), needed,
                        episode_task(config, spec.worker_controller, spec.policy_path),
                        cell_args=(spec.duration_s,), workers=workers, backend=backend,
                        ray_address=ray_address, progress=progress,
                        desc=f"{spec.controller} map", on_cell=on_cell)
    rows = [run.rows[source[c]] | {"alpha_deg": c[0]} for c in cells]
    result = MapResult(spec, [CellResult(**r) for r in rows], wall_s=run.wall_s,
                       computed=run.computed, workers=run.workers, backend=backend)
    result.write(Path(out_dir))
    return result


# --- the map's numbers -------------------------------------------------------------

@dataclass
class MapResult:
    spec: MapSpec
    cells: list[CellResult]
    wall_s: float = 0.0
    computed: int = 0
    workers: int = 1
    backend: str = "process"

    @property
    def grid(self) -> Grid:
        return self.spec.grid

    def recovered_grid(self) -> np.ndarray:
        """Boolean array [alpha index, beta index]."""
        alphas, betas = self.grid.alphas, self.grid.betas
        index = {(c.alpha_deg, c.beta_deg): c.recovered for c in self.cells}
        return np.array([[index[(a, b)] for b in betas] for a in alphas], dtype=bool)

    def summary(self) -> dict:
        return summarize(self.grid, self.recovered_grid(), self.spec.controller) | {
            "duration_s": self.spec.duration_s,
            "wall_s": round(self.wall_s, 3),
            "cells_computed": self.computed,
            "workers": self.workers,
            "backend": self.backend,
            "policy_sha256": self.spec.policy_sha256,
            "symmetry": self.spec.symmetry,
        }

    def write(self, out_dir: Path) -> None:
        from .plots import plot_recovery_map  # matplotlib: only when a map is written

        rows = [asdict(c) | {"recovered": c.recovered} for c in self.cells]
        _atomic_text(out_dir / "cells.json", json.dumps(rows, indent=1) + "\n")
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]) if rows else [])
        writer.writeheader()
        writer.writerows(rows)
        _atomic_text(out_dir / "cells.csv", buffer.getvalue())
        _atomic_text(out_dir / "summary.json", json.dumps(self.summary(), indent=2) + "\n")
        plot_recovery_map(self, out_dir / "recovery_map.png")


def cell_areas(grid: Grid) -> np.ndarray:
    """Each cell's area in the polar plane (radius beta in degrees), deg^2.

    Cell (alpha, beta) stands for the sector alpha +- dalpha/2, beta +-
    dbeta/2, whose area is dalpha (in rad) * beta * dbeta; together the
    cells tile the ring from dbeta/2 to beta_max + dbeta/2.
    """
    d_alpha = math.radians(grid.alpha_step)
    betas = np.array(grid.betas)
    return np.tile(d_alpha * betas * grid.beta_step, (len(grid.alphas), 1))


def summarize(grid: Grid, recovered: np.ndarray, controller: str) -> dict:
    areas = cell_areas(grid)
    betas = np.array(grid.betas)
    per_alpha, edge = {}, {}
    for i, alpha in enumerate(grid.alphas):
        rec = recovered[i]
        per_alpha[f"{alpha:g}"] = float(betas[rec].max()) if rec.any() else 0.0
        # The contiguous edge: every beta up to it recovered.
        k = 0
        while k < len(betas) and rec[k]:
            k += 1
        edge[f"{alpha:g}"] = float(betas[k - 1]) if k else 0.0
    return {
        "controller": controller,
        "cells": int(recovered.size),
        "recovered_cells": int(recovered.sum()),
        "recovered_fraction": float(recovered.mean()) if recovered.size else 0.0,
        "recovered_area_deg2": float(areas[recovered].sum()),
        "grid_area_deg2": float(areas.sum()),
        "alpha_step": grid.alpha_step,
        "beta_max": grid.beta_max,
        "beta_step": grid.beta_step,
        "max_recovered_beta_by_alpha": per_alpha,
        "recovery_edge_by_alpha": edge,
    }


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + f".{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def load_map(out_dir) -> MapResult:
    """A finished map read back from its folder."""
    out_dir = Path(out_dir)
    manifest = json.loads((out_dir / MANIFEST).read_text())
    grid = Grid(manifest["alpha_step"], manifest["beta_max"], manifest["beta_step"])
    spec = MapSpec(manifest["controller"], grid, manifest["duration_s"],
                   policy_sha256=manifest.get("policy_sha256"),
                   config_sha256=manifest.get("config_sha256", ""),
                   symmetry=bool(manifest.get("symmetry", False)))
    rows = json.loads((out_dir / "cells.json").read_text())
    cells = [CellResult(**{k: v for k, v in r.items() if k != "recovered"}) for r in rows]
    return MapResult(spec, cells)


# --- the LQR against the compound controller ------------------------------------------

def compare_maps(config: Config, grid: Grid, duration_s: float, policy_path, out_dir, *,
                 folder: Callable[[str], str] = lambda name: name,
                 workers: int | None = None, backend: str = "process",
                 ray_address: str | None = None,
                 progress: bool = True,
                 mpc: bool = False,
                 symmetry: bool = False,
                 others: tuple[str, ...] = ()) -> tuple[dict[str, "MapResult"], dict]:
    """The LQR and the compound controller (``policy_path``) mapped on one
    grid, each into ``out_dir / folder(name)`` (name "lqr", "compound", and
    "mpc" with ``mpc``), as ``run_map`` does; returns the maps by name and
    their ``comparison_summary`` (with ``mpc``, its "mpc" entry compares the
    MPC with the LQR the same way).  ``symmetry``: each map folded by the
    robot's symmetry (``MapSpec.symmetry``).  (The comparison figure is
    ``plots.plot_comparison(maps["lqr"], maps["compound"], path)``.)
    ``others``: more controllers by name (such as "library"), each mapped
    and compared with the LQR under its name in the summary."""
    out_dir = Path(out_dir)
    specs = {"lqr": make_spec(config, "lqr", grid, duration_s, symmetry=symmetry),
             "compound": make_spec(config, "compound", grid, duration_s, policy_path,
                                   symmetry=symmetry)}
    if mpc:
        specs["mpc"] = make_spec(config, "mpc", grid, duration_s, symmetry=symmetry)
    for name in others:
        specs[name] = make_spec(config, name, grid, duration_s, symmetry=symmetry)
    maps = {name: run_map(config, spec, out_dir / folder(name), workers=workers,
                          backend=backend, ray_address=ray_address, progress=progress)
            for name, spec in specs.items()}
    summary = comparison_summary(maps["lqr"], maps["compound"])
    if mpc:
        versus = comparison_summary(maps["lqr"], maps["mpc"])
        summary["mpc"] = {"summary": versus["compound"], "area_ratio": versus["area_ratio"],
                          "only_mpc": versus["only_compound"], "only_lqr": versus["only_lqr"]}
    for name in others:
        versus = comparison_summary(maps["lqr"], maps[name])
        summary[name] = {"summary": versus["compound"], "area_ratio": versus["area_ratio"],
                         f"only_{name}": versus["only_compound"],
                         "only_lqr": versus["only_lqr"]}
    return maps, summary


def comparison_summary(lqr: "MapResult", compound: "MapResult") -> dict:
    """Both summaries, the area ratio compound/LQR (None when the LQR recovers
    nothing), and the cells only one of them recovers."""
    a, b = lqr.recovered_grid(), compound.recovered_grid()
    s_l, s_c = lqr.summary(), compound.summary()
    area_l = s_l["recovered_area_deg2"]
    grid = lqr.grid
    only_c = [(grid.alphas[i], grid.betas[j]) for i, j in zip(*(b & ~a).nonzero())]
    return {
        "lqr": s_l,
        "compound": s_c,
        "area_ratio": (s_c["recovered_area_deg2"] / area_l) if area_l > 0 else None,
        "only_compound": int((b & ~a).sum()),
        "only_lqr": int((a & ~b).sum()),
        "only_compound_cells": only_c,
    }


PAPER_CASE = (210.0, 7.5)  # (alpha, beta) in degrees: the paper's example of figures 7 and 9


def pick_case(comparison: dict) -> tuple[tuple[float, float], str]:
    """A tilt only the compound controller recovers (from ``comparison_summary``):
    the one nearest the paper's, and why it was chosen; the paper's own when
    there is none."""
    cells = comparison["only_compound_cells"]
    if not cells:
        return PAPER_CASE, ("no cell where only the compound controller recovers: showing "
                            "the paper's case")

    def distance(cell):
        a, b = cell
        da = min(abs(a - PAPER_CASE[0]), 360 - abs(a - PAPER_CASE[0]))
        return (b - PAPER_CASE[1]) ** 2 + (da / 30.0) ** 2

    best = min(cells, key=distance)
    return (float(best[0]), float(best[1])), "the LQR falls and the compound controller recovers"
