"""A study: training runs (algorithms x seeds) run as tasks of the cell
runner, on a local process pool or on Ray (``ballbot study``).

Each run is an ordinary run folder, ``OUT/ALGORITHM_sSEED``, trained by
``loop.train`` from one training YAML with the study's overrides, the run's
algorithm, seed and step budget.  The study's folder is a cell-runner folder
(``cells.py``): its manifest holds the YAML's content and the overrides,
and ``cells.jsonl`` a row per finished (algorithm, seed, steps).  So:

- stopped (Ctrl-C, a kill, a lost machine: a run loses at most the steps
  since its last checkpoint), the same command again skips the
  finished runs and resumes each unfinished one from its checkpoint, which
  continues it bit for bit (``train --resume``);
- run again with a larger ``--steps``, it continues every run from where it
  stopped, and the learning curves continue;
- with more ``--seeds`` or ``--algorithms``, only the new runs start;
- the same command with ``--backend ray --ray-address ...`` runs the runs on
  a cluster that sees the same folder.

A run is one process (one core): runs scale by running several at once
(``--workers``), so a config that asks for environment workers
(``train.env_workers``) or a separate environment process
(``train.async_env``) is refused.  ``study.json`` and ``study.csv`` hold
the rows of the runs this invocation asked for, ``study.png`` their
evaluations' recovered fraction (or return) against environment steps, a
line per run; the YAML must not change while the study lasts (checked).
"""

import csv
import hashlib
import itertools
import json
import os
from dataclasses import dataclass
from pathlib import Path

from ballbot_drake.cells import CellTask, run_resumable
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.config import TrainingConfig, load_training_config
from ballbot_drake.training.errors import TrainingError

STUDY_JSON, STUDY_CSV, STUDY_PNG = "study.json", "study.csv", "study.png"


@dataclass(frozen=True)
class StudySpec:
    """What a study runs: the training YAML (path and text), the overrides
    (FIELD -> value, as ``train --set``), the algorithms, the seeds and the
    environment steps each run is trained to."""

    config_path: str
    config_text: str
    overrides: tuple  # ((field, value), ...), sorted
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    steps: int

    def manifest(self) -> dict:
        """What makes two invocations the same study (the algorithms, seeds
        and steps are not in it: a study grows by them)."""
        return {"kind": "study",
                "config_sha256": hashlib.sha256(self.config_text.encode()).hexdigest(),
                "overrides": [list(kv) for kv in self.overrides]}

    def runs(self) -> list[tuple[str, int, int]]:
        return [(a, s, self.steps) for a, s in itertools.product(self.algorithms, self.seeds)]


def run_name(algorithm: str, seed: int) -> str:
    return f"{algorithm}_s{seed}"


def make_spec(config_path, overrides: dict, algorithms, seeds, steps: int) -> StudySpec:
    """A checked study: every run's configuration is built (and validated)
    before anything runs."""
    config_path = Path(config_path).resolve()  # the workers (Ray actors too) read it
    if not config_path.is_file():
        raise TrainingError(f"--config: no such file: {config_path}")
    if not algorithms or not seeds:
        raise TrainingError("a study needs at least one algorithm and one seed")
    if steps <= 0:
        raise TrainingError(f"--steps must be positive, got {steps}")
    spec = StudySpec(str(config_path), config_path.read_text(),
                     tuple(sorted(overrides.items())), tuple(dict.fromkeys(algorithms)),
                     tuple(dict.fromkeys(int(s) for s in seeds)), int(steps))
    for algorithm in spec.algorithms:  # an unknown name or field: an error before any run
        run_config(spec, algorithm, spec.seeds[0], spec.steps)
    return spec


def run_config(spec: StudySpec, algorithm: str, seed: int, steps: int) -> TrainingConfig:
    """One run's configuration: the YAML, the overrides, then its algorithm,
    seed and steps."""
    path = Path(spec.config_path)
    if path.read_text() != spec.config_text:
        raise TrainingError(f"{path} has changed since the study began: restore it, or start "
                            "another study (--out)")
    config = load_training_config(path,
                                  {**dict(spec.overrides), "algorithm": algorithm,
                                   "train.seed": seed, "train.total_steps": steps})
    t = config.train
    if t.env_workers > 0 or t.async_env:
        raise TrainingError("a study runs each run in one process: set train.env_workers 0 "
                            "and train.async_env false (runs go in parallel by --workers)")
    return config


# --- the task each worker runs (module level: it pickles by name) -------------------

_SPEC: StudySpec | None = None
_OUT: Path | None = None


def _init(spec: StudySpec, out_dir: str, parent_pid: int, *, one_thread: bool) -> None:
    global _SPEC, _OUT
    _SPEC, _OUT = spec, Path(out_dir)
    if one_thread:  # a worker process (or a Ray actor)
        import torch

        torch.set_num_threads(1)
        if os.getppid() == parent_pid or os.getppid() == 1:  # a pool worker, not a Ray actor
            _interrupt_when_orphaned(parent_pid)


def _interrupt_when_orphaned(parent_pid: int) -> None:
    """Linux: a SIGINT to this pool worker when the study's process ends,
    however it ends (a kill, a lost terminal).  The run then saves its
    checkpoint and stops, as on Ctrl-C, instead of training on for hours
    beside the next invocation of the study, which would resume the same
    run.  Elsewhere nothing is done."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
    except OSError:
        return
    PR_SET_PDEATHSIG = 1
    # Started in the background by a script, the worker inherits SIGINT
    # ignored; it is this worker's own signal now, so Python's handler.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGINT) == 0 and os.getppid() != parent_pid:
        os.kill(os.getpid(), signal.SIGINT)  # the parent was gone already


def _run(item: tuple) -> dict:
    from ballbot_drake.training.loop import train

    algorithm, seed, steps = item
    run_dir = _OUT / run_name(algorithm, seed)
    config = run_config(_SPEC, algorithm, seed, steps)
    resume = (run_dir / CHECKPOINT).is_file()
    row = {"algorithm": algorithm, "seed": seed, "steps": steps, "run": run_dir.name,
           "resumed": resume}
    if resume:
        counters = read_checkpoint(run_dir / CHECKPOINT)["counters"]
        if counters["step"] >= steps:  # trained there already (its row was not recorded)
            last = (read_progress(run_dir) or [{}])[-1]
            return {**row, "trained_steps": int(counters["step"]),
                    "episodes": int(counters["episodes_done"]),
                    "wall_s": round(float(counters["wall_time"]), 1),
                    "final_mean_return": last.get("eval_mean_return"),
                    "final_recovered_fraction": last.get("eval_recovered_fraction"),
                    **best_evaluation(run_dir)}
    try:
        result = train(config, run_dir, resume=resume, progress=False)
    except TrainingError as err:
        raise TrainingError(f"{run_dir.name}: {err}") from None
    final = result.final_eval
    return {**row, "trained_steps": result.steps, "episodes": result.episodes,
            "wall_s": round(result.wall_time, 1),
            "final_mean_return": None if final is None else final.mean_return,
            "final_recovered_fraction": None if final is None else final.recovered_fraction,
            **best_evaluation(run_dir)}


def _key(row: dict) -> tuple:
    return (row["algorithm"], row["seed"], row["steps"])


def best_evaluation(run_dir) -> dict:
    """The best row of a run's progress.csv (recovered fraction first, then
    the return, as best_policy.pt is chosen)."""
    rows = read_progress(run_dir)
    if not rows:
        return {"best_step": None, "best_recovered_fraction": None, "best_mean_return": None}

    def score(r):
        rec = r["eval_recovered_fraction"]
        return (-1.0 if rec is None else rec, r["eval_mean_return"])
    best = max(rows, key=score)
    return {"best_step": best["step"], "best_recovered_fraction": best["eval_recovered_fraction"],
            "best_mean_return": best["eval_mean_return"]}


def read_progress(run_dir) -> list[dict]:
    """progress.csv as numbers (an empty recovered fraction as None)."""
    path = Path(run_dir) / "progress.csv"
    if not path.is_file():
        return []
    out = []
    with open(path) as fh:
        for row in csv.DictReader(fh):
            rec = row.get("eval_recovered_fraction") or ""
            out.append({"step": int(float(row["step"])),
                        "eval_mean_return": float(row["eval_mean_return"]),
                        "eval_recovered_fraction": float(rec) if rec else None})
    return out


# --- the study ------------------------------------------------------------------------

def run_study(spec: StudySpec, out_dir, *, workers: int | None = None, backend: str = "process",
              ray_address: str | None = None, progress: bool = True) -> list[dict]:
    """Runs every (algorithm, seed) of ``spec`` to ``spec.steps`` (those
    finished in ``out_dir`` before are skipped), ``workers`` at a time (None:
    one a core), writes study.json, study.csv
    and study.png, and returns the rows of the runs of ``spec``."""
    out_dir = Path(out_dir)
    runs = spec.runs()
    task = CellTask(_init, (spec, str(out_dir.resolve()), os.getpid()), _run, _key)
    result = run_resumable(out_dir, spec.manifest(), runs, task,
                           workers=min(workers or os.cpu_count() or 1, len(runs)),
                           backend=backend,
                           ray_address=ray_address, progress=progress, desc="runs")
    rows = [result.rows[r] for r in runs]
    write_outputs(out_dir, rows)
    return rows


def write_outputs(out_dir, rows: list[dict]) -> None:
    out_dir = Path(out_dir)
    (out_dir / STUDY_JSON).write_text(json.dumps(rows, indent=2) + "\n")
    with open(out_dir / STUDY_CSV, "w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot_study(out_dir, rows, out_dir / STUDY_PNG)


def plot_study(out_dir, rows: list[dict], path) -> Path:
    """The evaluations of every run against environment steps: the
    recovered fraction where the env reports one, else the mean return."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ylabel = "evaluation: mean return"
    for row in rows:
        curve = read_progress(Path(out_dir) / row["run"])
        if not curve:
            continue
        steps = [r["step"] for r in curve]
        if curve[0]["eval_recovered_fraction"] is not None:
            ylabel = "evaluation: recovered fraction"
            values = [r["eval_recovered_fraction"] for r in curve]
        else:
            values = [r["eval_mean_return"] for r in curve]
        ax.plot(steps, values, marker=".", label=row["run"])
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
