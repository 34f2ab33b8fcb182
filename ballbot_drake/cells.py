"""The resumable cell runner: a list of cells run once each, in a local
process pool or as Ray actors, each finished cell appended to
``cells.jsonl`` as it arrives.

A cell is a tuple key (a map's ``(alpha, beta)``); what runs it is a
``CellTask`` given by the caller: an initialiser run once per worker (a
worker holds one EpisodeRunner, which takes about a second to build) and a
function from the cell's arguments to its row, a JSON-able dict.  Both are
module-level functions so that they pickle by name into spawned processes
and Ray actors.  This module knows nothing of controllers or grids.

A folder is one run: its manifest (``sweep.json``) says what was run, and
a folder whose manifest differs is refused rather than mixed in.  Rows are
flushed one by one, so a killed run resumes with the cells it finished; a
last line cut by the kill is dropped on reading (that cell runs again) and
the next append starts on a fresh line.
"""

import json
import multiprocessing as mp
import os
import socket
import time
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

BACKENDS = ("process", "ray")
# The manifest's file name: maps and robustness folders on disk carry it.
MANIFEST = "sweep.json"
CELLS_JSONL = "cells.jsonl"


class CellsError(ValueError):
    """A run of cells that cannot go as asked (backend, workers, a folder
    holding another run, Ray not reachable)."""


@dataclass(frozen=True)
class CellTask:
    """What the workers run.  ``init(*init_args, one_thread=...)`` once per
    worker (``one_thread`` is True in a worker process or actor, which keeps
    to one core, and False when the cells run in the caller's own process);
    then ``run(cell + cell_args)`` per cell, returning the cell's row;
    ``key(row)`` is the cell a row (read back from ``cells.jsonl``) belongs
    to.  ``init`` and ``run`` must be module-level functions."""

    init: Callable[..., None]
    init_args: tuple
    run: Callable[[tuple], dict]
    key: Callable[[dict], Hashable]


# --- the backend --------------------------------------------------------------------

def check_backend(backend: str, workers: int | None, ray_address: str | None) -> int:
    """The worker count (one a core when None), after checking the backend
    and the Ray address before anything is written; CellsError otherwise."""
    if backend not in BACKENDS:
        raise CellsError(f"unknown backend {backend!r}: choose {' or '.join(BACKENDS)}")
    if workers is None:
        workers = os.cpu_count() or 1
    if not isinstance(workers, int) or workers < 1:
        raise CellsError(f"workers must be a positive integer, got {workers}")
    if ray_address is not None and backend != "ray":
        raise CellsError("--ray-address needs --backend ray")
    if backend == "ray":
        try:
            import ray  # noqa: F401  (optional: the '.[ray]' extra)
        except ImportError:
            raise CellsError("the Ray backend needs Ray: pip install '.[ray]'") from None
        if ray_address and ray_address != "auto":
            _check_reachable(ray_address)
    return workers


def start_ray(workers: int, ray_address: str | None) -> bool:
    """Connects to the Ray cluster at ``ray_address`` or starts a local Ray with
    ``workers`` CPUs, unless Ray is running in this process already; returns
    whether it started it here (then the caller shuts it down).  CellsError
    with one line if it cannot."""
    import ray  # optional: the '.[ray]' extra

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
        raise CellsError(f"cannot start or reach {target}: {first[:200]}") from None
    return True


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Fails fast (Ray itself retries for minutes) if host:port does not answer."""
    text = address if "://" in address else f"ray://{address}"
    parts = urlsplit(text)
    host, port = parts.hostname, parts.port
    if not host or not port:
        raise CellsError(f"--ray-address must look like host:port or ray://host:port, got "
                         f"{address!r}")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as err:
        raise CellsError(f"cannot reach the Ray cluster at {address}: {err.strerror or err}"
                         ) from None


# --- the folder: manifest and cells.jsonl -------------------------------------------

def read_done(out_dir, manifest: dict, key: Callable[[dict], Hashable]) -> dict:
    """The rows already finished in ``out_dir``, by cell; CellsError when the
    folder's manifest is not ``manifest`` (another run's cells are refused,
    not mixed in).  A line that does not parse is one cut by a kill: it is
    dropped, and its cell runs again."""
    out_dir = Path(out_dir)
    manifest_path, cells_path = out_dir / MANIFEST, out_dir / CELLS_JSONL
    if not cells_path.exists():
        return {}
    if manifest_path.exists():
        old = json.loads(manifest_path.read_text())
        if old != manifest:
            diff = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
            raise CellsError(f"{out_dir} holds a different sweep (differs in "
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
                continue
            done[key(row)] = row
    return done


def write_manifest(out_dir, manifest: dict) -> None:
    (Path(out_dir) / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")


def open_log(out_dir):
    """``cells.jsonl`` opened for appending, on a fresh line: when a kill cut
    the last line short, a newline ends it first (``read_done`` drops it)."""
    path = Path(out_dir) / CELLS_JSONL
    cut = False
    if path.exists() and path.stat().st_size:
        with open(path, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            cut = fh.read(1) != b"\n"
    sink = open(path, "a")
    if cut:
        sink.write("\n")
    return sink


# --- running cells ------------------------------------------------------------------

@dataclass
class CellRun:
    """What ``run_resumable`` did: every finished row by cell (earlier runs'
    included), how many cells it computed, on how many workers, and the wall
    time of the computing."""

    rows: dict
    computed: int
    workers: int
    wall_s: float


def run_resumable(out_dir, manifest: dict, cells: Iterable[tuple], task: CellTask, *,
                  cell_args: tuple = (), workers: int | None = None,
                  backend: str = "process", ray_address: str | None = None,
                  progress: bool = True, desc: str = "cells",
                  on_cell: Callable[[dict], None] | None = None) -> CellRun:
    """Runs each of ``cells`` not yet in ``out_dir/cells.jsonl`` (as
    ``task.run(cell + cell_args)``), appending its row there as it arrives,
    and calls ``on_cell(row)`` after each.  The backend is checked and the
    folder refused when it holds another run before anything runs."""
    workers = check_backend(backend, workers, ray_address)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    done = read_done(out_dir, manifest, task.key)
    write_manifest(out_dir, manifest)
    cells = list(cells)
    todo = [c for c in cells if c not in done]
    start = time.perf_counter()
    if todo:
        with open_log(out_dir) as sink:
            def record(row: dict) -> None:
                done[task.key(row)] = row
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                if on_cell is not None:
                    on_cell(row)

            _execute(task, [c + cell_args for c in todo], record, workers, backend,
                     ray_address, progress, desc, total=len(cells),
                     already=len(cells) - len(todo))
    return CellRun(done, len(todo), workers, time.perf_counter() - start)


def run_cells(task: CellTask, items: list[tuple], record: Callable[[dict], None], *,
              workers: int = 1, backend: str = "process", ray_address: str | None = None,
              progress: bool = False, desc: str = "cells", total: int | None = None,
              already: int = 0) -> None:
    """Runs ``task.run(item)`` for each of ``items`` and gives each row to
    ``record`` as it arrives (in no fixed order with several workers): in
    this process with one worker and the process backend, else in a pool of
    ``workers`` spawned processes or ``workers`` Ray actors.  Nothing is
    written; ``run_resumable`` is the logged, resumable run."""
    workers = check_backend(backend, workers, ray_address)
    _execute(task, items, record, workers, backend, ray_address, progress, desc,
             total=len(items) if total is None else total, already=already)


def _execute(task: CellTask, items: list[tuple], record: Callable[[dict], None], workers: int,
             backend: str, ray_address: str | None, progress: bool, desc: str, total: int,
             already: int) -> None:
    """``run_cells`` once the backend is checked."""
    bar = _progress_bar(total, already,
                        f"{desc} (ray)" if backend == "ray" else desc) if progress else None

    def one(row: dict) -> None:
        record(row)
        if bar is not None:
            bar.update()

    try:
        if backend == "ray":
            _run_ray(task, items, workers, ray_address, one)
        elif workers == 1:
            task.init(*task.init_args, one_thread=False)
            for item in items:
                one(task.run(item))
        else:
            # "spawn": Drake and torch do not like fork()ed interpreters.
            with mp.get_context("spawn").Pool(workers, initializer=_init_in_worker,
                                              initargs=(task.init, task.init_args)) as pool:
                for row in pool.imap_unordered(task.run, items, chunksize=1):
                    one(row)
    finally:
        if bar is not None:
            bar.close()


def _progress_bar(total: int, already: int, desc: str):
    from tqdm import tqdm  # only with a progress bar

    return tqdm(total=total, initial=already, desc=desc, unit="cell", dynamic_ncols=True)


def _init_in_worker(init: Callable[..., None], init_args: tuple) -> None:
    init(*init_args, one_thread=True)


class _RayWorker:
    """A Ray actor running one worker's ``init`` and then its cells (made a
    Ray actor class in ``_run_ray``: Ray is optional)."""

    def __init__(self, init: Callable[..., None], init_args: tuple, run: Callable):
        init(*init_args, one_thread=True)
        self._run = run

    def run(self, item: tuple) -> dict:
        return self._run(item)


def _run_ray(task: CellTask, items: list[tuple], workers: int, ray_address: str | None,
             record: Callable[[dict], None]) -> None:
    """``workers`` actors, each given its next cell as it returns one."""
    import ray  # optional: check_backend has checked that it imports

    started_here = start_ray(workers, ray_address)
    try:
        actor_class = ray.remote(num_cpus=1)(_RayWorker)
        actors = [actor_class.remote(task.init, task.init_args, task.run)
                  for _ in range(workers)]
        queue = list(items)
        pending = {}
        for actor in actors:
            if queue:
                pending[actor.run.remote(queue.pop(0))] = actor
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            actor = pending.pop(ready[0])
            record(ray.get(ready[0]))
            if queue:
                pending[actor.run.remote(queue.pop(0))] = actor
        for actor in actors:
            ray.kill(actor)
    finally:
        if started_here:
            ray.shutdown()
