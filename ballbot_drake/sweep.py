"""Recovery-area maps: one episode per initial tilt (alpha, beta) on a grid.

``run_map`` runs the cells of a grid in a local process pool or as Ray
tasks, appends each finished cell to ``cells.jsonl`` in the output folder as
it arrives (so an interrupted sweep resumes without recomputing them), and
writes ``cells.csv``, ``cells.json``, ``summary.json`` and the polar figure.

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
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .params import Config, dump_config
from .recovery import MAX_BETA_DEG

BACKENDS = ("process", "ray")
MANIFEST = "sweep.json"
CELLS_JSONL = "cells.jsonl"


class SweepError(ValueError):
    """A sweep that cannot run as asked (bad grid, mismatched resume, ...)."""


@dataclass(frozen=True)
class Grid:
    alpha_step: float
    beta_max: float
    beta_step: float

    def __post_init__(self):
        for name in ("alpha_step", "beta_max", "beta_step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise SweepError(f"{name.replace('_', '-')} must be a positive number, "
                                 f"got {value}")
        if self.alpha_step > 360:
            raise SweepError(f"alpha-step must be at most 360, got {self.alpha_step:g}")
        if self.beta_max > MAX_BETA_DEG:
            raise SweepError(f"beta-max must be at most {MAX_BETA_DEG:g} degrees, got "
                             f"{self.beta_max:g}")
        if self.beta_step > self.beta_max:
            raise SweepError(f"beta-step ({self.beta_step:g}) exceeds beta-max "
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


def _init_worker(config_yaml: str, controller: str, policy_path: str | None,
                 one_thread: bool = True) -> None:
    """Builds one EpisodeRunner per worker process (about a second).
    ``one_thread``: a worker process keeps to one core (not set when the
    cells run in the caller's own process)."""
    if one_thread:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        import torch

        torch.set_num_threads(1)
    from pydrake.common.yaml import yaml_load_typed

    from .recovery import EpisodeRunner

    config = yaml_load_typed(schema=Config, data=config_yaml)
    policy = None
    if policy_path is not None:
        from .policy import load_policy

        policy = load_policy(policy_path)
    _WORKER["runner"] = EpisodeRunner(config, controller, policy)


def _run_cell(args: tuple[float, float, float]) -> dict:
    alpha, beta, duration = args
    result = _WORKER["runner"].run(alpha, beta, duration)
    return asdict(cell_from_episode(result))


class _RayWorker:
    """A Ray actor holding one EpisodeRunner (defined lazily: Ray is optional)."""

    def __init__(self, config_yaml, controller, policy_path):
        _init_worker(config_yaml, controller, policy_path)

    def run(self, alpha, beta, duration):
        return _run_cell((alpha, beta, duration))


# --- the sweep -------------------------------------------------------------------

@dataclass
class SweepSpec:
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


def symmetry_refusal(config: Config, controller: str) -> str | None:
    """Why a map of ``controller`` on ``config`` may not be folded by the
    robot's symmetry (None when it may).  The closed loop has the dihedral
    symmetry of three wheels 120 degrees apart when the plant has it (the
    wheels so placed; the ball's mesh turned to match, or point contact),
    the controller has it (the LQR and the MPC on the tilt vector; the
    compound controller only with its residual in the canonical wedge) and
    nothing in ``truth`` picks a direction (noise, a push)."""
    from .control.symmetry import three_wheels_120_apart

    azimuths = list(config.robot.wheel_azimuths_deg)
    if not three_wheels_120_apart(azimuths):
        return f"the wheels are not three 120 deg apart ({azimuths})"
    contact = config.contact
    if contact.ball_floor_contact == "compliant_floor" or (
            contact.ball_floor_contact == "compliant_ball" and not contact.ball_mesh_diagonal_up):
        return ("the ball's contact mesh does not have the robot's symmetry (it has with "
                "contact.ball_mesh_diagonal_up and ball_floor_contact compliant_ball, or point)")
    if controller == "compound" and config.controller.residual_wedge_deg is None:
        return ("the policy acts in the robot's frame (controller.residual_wedge_deg null), "
                "which need not be symmetric")
    t = config.truth
    if any((t.tilt_noise_deg, t.rate_noise_deg_s, t.velocity_noise, t.wheel_speed_noise)):
        return "the sensor noise (truth.*_noise) differs from direction to direction"
    if t.push_impulse > 0 and not t.push_along_alpha:
        return "the push (truth.push_impulse) has a direction of its own"
    return None


def orbit_representatives(grid: Grid, wheel_azimuths_deg) -> dict[float, float]:
    """For each of the grid's directions, the first direction of its orbit
    under the robot's symmetry group (``control.symmetry.direction_orbit``);
    a ``SweepError`` when the grid's directions are not closed under it."""
    from .control.symmetry import direction_orbit

    alphas = grid.alphas

    def find(a: float) -> float | None:
        return next((b for b in alphas if abs((a - b + 180.0) % 360.0 - 180.0) < 1e-6), None)

    reps: dict[float, float] = {}
    for alpha in alphas:
        if alpha in reps:
            continue
        images = [find(a) for a in direction_orbit(alpha, wheel_azimuths_deg)]
        if any(b is None for b in images):
            raise SweepError(f"--symmetry needs directions that the robot's symmetry maps "
                             f"onto each other; those of alpha-step {grid.alpha_step:g} "
                             "are not (with the default wheels 30, 15 or 10 are)")
        for b in images:
            reps.setdefault(b, alpha)
    return reps


def make_spec(config: Config, controller: str, grid: Grid, duration_s: float,
              policy_path=None, *, symmetry: bool = False) -> SweepSpec:
    if controller not in ("lqr", "compound", "mpc", "passive"):
        raise SweepError(f"unknown controller {controller!r}: choose lqr, compound, mpc "
                         "or passive")
    if controller == "compound" and policy_path is None:
        raise SweepError("a compound map needs --policy (a trained policy file)")
    if controller != "compound" and policy_path is not None:
        raise SweepError("--policy is only used with --controller compound")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise SweepError(f"duration must be positive, got {duration_s}")
    sha = None
    if policy_path is not None:
        if not Path(policy_path).is_file():
            raise SweepError(f"policy file not found: {policy_path}")
        from .policy import load_policy

        load_policy(policy_path)  # a corrupt file fails here, before any worker starts
        sha = file_sha256(policy_path)
    if symmetry:
        reason = symmetry_refusal(config, controller)
        if reason is not None:
            raise SweepError(f"--symmetry: {reason}; map every direction instead")
        orbit_representatives(grid, config.robot.wheel_azimuths_deg)
    config_sha = hashlib.sha256(dump_config(config).encode()).hexdigest()
    return SweepSpec(controller, grid, float(duration_s),
                     None if policy_path is None else str(Path(policy_path).resolve()),
                     sha, config_sha, symmetry=bool(symmetry))


def _read_done(out_dir: Path, spec: SweepSpec) -> dict[tuple[float, float], dict]:
    """Cells already finished in out_dir (refusing another sweep's results)."""
    manifest_path = out_dir / MANIFEST
    cells_path = out_dir / CELLS_JSONL
    if not cells_path.exists():
        return {}
    if manifest_path.exists():
        old = json.loads(manifest_path.read_text())
        if old != spec.manifest():
            diff = sorted(k for k in spec.manifest() if old.get(k) != spec.manifest()[k])
            raise SweepError(f"{out_dir} holds a different sweep (differs in "
                             f"{', '.join(diff)}): choose another --out or delete it")
    done = {}
    with open(cells_path) as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill: that cell runs again
            done[(float(row["alpha_deg"]), float(row["beta_deg"]))] = row
    return done


def run_map(config: Config, spec: SweepSpec, out_dir, *, workers: int | None = None,
            backend: str = "process", ray_address: str | None = None,
            progress: bool = True,
            on_cell: Callable[[dict], None] | None = None) -> "MapResult":
    """Runs every cell not yet in out_dir/cells.jsonl and writes the map."""
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}: choose {' or '.join(BACKENDS)}")
    if workers is None:
        workers = os.cpu_count() or 1
    if not isinstance(workers, int) or workers < 1:
        raise SweepError(f"workers must be a positive integer, got {workers}")
    if ray_address is not None and backend != "ray":
        raise SweepError("--ray-address needs --backend ray")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise SweepError("the Ray backend needs Ray: pip install '.[ray]'") from None
        if ray_address and ray_address != "auto":
            _check_reachable(ray_address)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    done = _read_done(out_dir, spec)
    (out_dir / MANIFEST).write_text(json.dumps(spec.manifest(), indent=2) + "\n")
    cells = spec.grid.cells()
    source = {c: c for c in cells}  # the cell whose episode stands for c
    if spec.symmetry:
        reps = orbit_representatives(spec.grid, config.robot.wheel_azimuths_deg)
        source = {(a, b): (reps[a], b) for a, b in cells}
    needed = list(dict.fromkeys(source.values()))
    todo = [c for c in needed if c not in done]
    start = time.perf_counter()
    if todo:
        cells_path = out_dir / CELLS_JSONL
        if cells_path.exists() and cells_path.stat().st_size:
            with open(cells_path, "rb") as fh:  # a kill may have cut the last line
                fh.seek(-1, os.SEEK_END)
                cut = fh.read(1) != b"\n"
            if cut:
                with open(cells_path, "a") as fh:
                    fh.write("\n")
        with open(cells_path, "a") as sink:
            def record(row: dict) -> None:
                done[(row["alpha_deg"], row["beta_deg"])] = row
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                if on_cell is not None:
                    on_cell(row)

            runner = _run_ray if backend == "ray" else _run_processes
            runner(config, spec, todo, workers, record, progress, ray_address,
                   total=len(needed), already=len(needed) - len(todo))
    wall = time.perf_counter() - start
    rows = [done[source[c]] | {"alpha_deg": c[0]} for c in cells]
    result = MapResult(spec, [CellResult(**r) for r in rows], wall_s=wall,
                       computed=len(todo), workers=workers, backend=backend)
    result.write(out_dir)
    return result


def _progress_bar(total, already, desc):
    from tqdm import tqdm

    return tqdm(total=total, initial=already, desc=desc, unit="cell", dynamic_ncols=True)


def _run_processes(config, spec, todo, workers, record, progress, ray_address, total, already):
    args = [(a, b, spec.duration_s) for a, b in todo]
    init = (dump_config(config), spec.controller, spec.policy_path)
    bar = _progress_bar(total, already, f"{spec.controller} map") if progress else None
    try:
        if workers == 1:
            _init_worker(*init, one_thread=False)
            for item in args:
                record(_run_cell(item))
                if bar:
                    bar.update()
            return
        import multiprocessing as mp

        # "spawn": Drake and torch do not like fork()ed interpreters.
        with mp.get_context("spawn").Pool(workers, initializer=_init_worker,
                                          initargs=init) as pool:
            for row in pool.imap_unordered(_run_cell, args, chunksize=1):
                record(row)
                if bar:
                    bar.update()
    finally:
        if bar:
            bar.close()


def _run_ray(config, spec, todo, workers, record, progress, ray_address, total, already):
    import ray  # run_map has checked that it imports

    started_here = start_ray(workers, ray_address)
    bar = _progress_bar(total, already, f"{spec.controller} map (ray)") if progress else None
    try:
        actor_class = ray.remote(num_cpus=1)(_RayWorker)
        init = (dump_config(config), spec.controller, spec.policy_path)
        actors = [actor_class.remote(*init) for _ in range(workers)]
        queue = list(todo)
        pending = {}
        for actor in actors:
            if queue:
                a, b = queue.pop(0)
                pending[actor.run.remote(a, b, spec.duration_s)] = actor
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            ref = ready[0]
            actor = pending.pop(ref)
            record(ray.get(ref))
            if bar:
                bar.update()
            if queue:
                a, b = queue.pop(0)
                pending[actor.run.remote(a, b, spec.duration_s)] = actor
        for actor in actors:
            ray.kill(actor)
    finally:
        if bar:
            bar.close()
        if started_here:
            ray.shutdown()


def start_ray(workers: int, ray_address: str | None) -> bool:
    """Connects to the Ray cluster at ``ray_address`` or starts a local Ray with
    ``workers`` CPUs, unless Ray is running in this process already; returns
    whether it started it here (then the caller shuts it down).  SweepError
    with one line if it cannot."""
    import ray

    if ray.is_initialized():
        return False
    if ray_address and ray_address != "auto":
        _check_reachable(ray_address)
    try:
        if ray_address:
            ray.init(address=ray_address, log_to_driver=False,
                     runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}})
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    except Exception as err:  # ConnectionError, RuntimeError, ValueError ...
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        target = f"the Ray cluster at {ray_address}" if ray_address else "a local Ray"
        raise SweepError(f"cannot start or reach {target}: {first[:200]}") from None
    return True


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Fails fast (Ray itself retries for minutes) if host:port does not answer."""
    import socket
    from urllib.parse import urlsplit

    text = address if "://" in address else f"ray://{address}"
    parts = urlsplit(text)
    host, port = parts.hostname, parts.port
    if not host or not port:
        raise SweepError(f"--ray-address must look like host:port or ray://host:port, got "
                         f"{address!r}")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as err:
        raise SweepError(f"cannot reach the Ray cluster at {address}: {err.strerror or err}"
                         ) from None


# --- the map's numbers -------------------------------------------------------------

@dataclass
class MapResult:
    spec: SweepSpec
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
        from .plots import plot_recovery_map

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
    spec = SweepSpec(manifest["controller"], grid, manifest["duration_s"],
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
                 symmetry: bool = False) -> tuple[dict[str, "MapResult"], dict]:
    """The LQR and the compound controller (``policy_path``) mapped on one
    grid, each into ``out_dir / folder(name)`` (name "lqr", "compound", and
    "mpc" with ``mpc``), as ``run_map`` does; returns the maps by name and
    their ``comparison_summary`` (with ``mpc``, its "mpc" entry compares the
    MPC with the LQR the same way).  ``symmetry``: each map folded by the
    robot's symmetry (``SweepSpec.symmetry``).  (The comparison figure is
    ``plots.plot_comparison(maps["lqr"], maps["compound"], path)``.)"""
    out_dir = Path(out_dir)
    specs = {"lqr": make_spec(config, "lqr", grid, duration_s, symmetry=symmetry),
             "compound": make_spec(config, "compound", grid, duration_s, policy_path,
                                   symmetry=symmetry)}
    if mpc:
        specs["mpc"] = make_spec(config, "mpc", grid, duration_s, symmetry=symmetry)
    maps = {name: run_map(config, spec, out_dir / folder(name), workers=workers,
                          backend=backend, ray_address=ray_address, progress=progress)
            for name, spec in specs.items()}
    summary = comparison_summary(maps["lqr"], maps["compound"])
    if mpc:
        versus = comparison_summary(maps["lqr"], maps["mpc"])
        summary["mpc"] = {"summary": versus["compound"], "area_ratio": versus["area_ratio"],
                          "only_mpc": versus["only_compound"], "only_lqr": versus["only_lqr"]}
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
