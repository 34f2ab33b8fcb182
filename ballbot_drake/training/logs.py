"""A run's logs: progress.csv (one row per evaluation), episodes.csv (one row
per training episode), tensorboard/ (when torch.utils.tensorboard imports)
and learning_curve.png, all in the run folder.

Their rows are kept in memory too, so that the checkpoint holds them and a
resumed run's files continue where they were.
"""

import csv
import io
import math
import time
from pathlib import Path

import numpy as np

from ballbot_drake.policy_file import atomic_write_bytes

PROGRESS_FIELDS = ["step", "episodes", "wall_time", "steps_per_s", "eval_mean_return",
                   "eval_std_return", "eval_recovered_fraction", "eval_nonfinite_episodes",
                   "critic_loss", "actor_loss", "critic_l2", "q_mean", "n_updates"]
EPISODE_FIELDS = ["step", "episode", "return", "length"]


class CsvLog:
    """Rows kept in memory, appended to a CSV; the header grows when needed."""

    def __init__(self, path: Path, fieldnames: list[str], rows: list[dict] | None = None):
        self.path, self.rows = path, list(rows or [])
        self.fieldnames = list(fieldnames)
        for row in self.rows:
            self.fieldnames += [k for k in row if k not in self.fieldnames]
        self.rewrite()

    def append(self, row: dict) -> None:
        self.rows.append(row)
        if any(k not in self.fieldnames for k in row):
            self.fieldnames += [k for k in row if k not in self.fieldnames]
            self.rewrite()
            return
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, self.fieldnames).writerow(row)

    def rewrite(self) -> None:
        text = io.StringIO()
        writer = csv.DictWriter(text, self.fieldnames)
        writer.writeheader()
        writer.writerows(self.rows)
        atomic_write_bytes(self.path, text.getvalue().encode())


class TensorBoard:
    """SummaryWriter if torch.utils.tensorboard imports, else nothing."""

    def __init__(self, log_dir: Path):
        try:
            from torch.utils.tensorboard import SummaryWriter  # (optional)
            self.writer = SummaryWriter(str(log_dir))
        except Exception:  # tensorboard not installed: skip silently
            self.writer = None

    def scalars(self, values: dict, step: int, prefix: str) -> None:
        if self.writer is not None:
            for key, value in values.items():
                if is_number(value) and math.isfinite(value):
                    self.writer.add_scalar(f"{prefix}/{key}", value, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


class RunLogs:
    """The logs of one run folder; ``rows`` (the checkpoint's "logs") restore them."""

    def __init__(self, run_dir: Path, title: str, rows: dict | None = None):
        rows = rows or {"progress": [], "episodes": []}
        self.progress = CsvLog(run_dir / "progress.csv", PROGRESS_FIELDS, rows["progress"])
        self.episodes = CsvLog(run_dir / "episodes.csv", EPISODE_FIELDS, rows["episodes"])
        self.tensorboard = TensorBoard(run_dir / "tensorboard")
        self.curve, self.title = run_dir / "learning_curve.png", title

    @property
    def rows(self) -> dict:
        return {"progress": self.progress.rows, "episodes": self.episodes.rows}

    def evaluation(self, row: dict) -> None:
        """A progress.csv row (and its scalars); the learning curve redrawn."""
        self.progress.append(row)
        self.tensorboard.scalars({k: v for k, v in row.items() if k != "step"}, row["step"],
                                 "progress")
        self.replot()

    def episode(self, row: dict) -> None:
        """An episodes.csv row (step, episode, return, length, the info's scalars)."""
        self.episodes.append(row)
        self.tensorboard.scalars({"return": row["return"], "length": row["length"]},
                                 row["step"], "train")

    def last_evaluated_step(self) -> int | None:
        return self.progress.rows[-1]["step"] if self.progress.rows else None

    def replot(self) -> None:
        plot_learning_curve(self.curve, self.episodes.rows, self.progress.rows,
                            title=self.title)

    def close(self) -> None:
        self.tensorboard.close()


class StepRate:
    """Environment steps per second of training time (evaluations left out),
    since the last ``restart``: progress.csv's steps_per_s."""

    def __init__(self, step: int):
        self.restart(step)

    def restart(self, step: int) -> None:
        self.mark, self.seconds = step, 0.0

    def add(self, since: float) -> None:
        """The time from ``since`` (a time.perf_counter()) to now was training."""
        self.seconds += time.perf_counter() - since

    def per_s(self, step: int) -> float:
        return round((step - self.mark) / max(self.seconds, 1e-9), 2)


def scalar_info(info: dict) -> dict:
    """The scalar (bool/int/float) entries of an info dict, as plain values."""
    out = {}
    for key, value in info.items():
        if isinstance(value, np.ndarray) and value.size == 1:
            value = value.reshape(()).item()
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, (bool, int, float)):
            out[str(key)] = value
    return out


def is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def plot_learning_curve(path: Path, episode_rows: list[dict], progress_rows: list[dict],
                        title: str = "") -> None:
    """Training returns (with a moving average) and evaluation mean +- std."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # (heavy)
    from matplotlib.figure import Figure

    has_rec = any(is_number(r.get("eval_recovered_fraction")) for r in progress_rows)
    fig = Figure(figsize=(8, 6 if has_rec else 4.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2 if has_rec else 1, 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    if episode_rows:
        steps = np.array([r["step"] for r in episode_rows], dtype=float)
        rets = np.array([r["return"] for r in episode_rows], dtype=float)
        ax.plot(steps, rets, color="tab:blue", alpha=0.25, lw=0.8, label="training episode")
        window = max(1, min(20, len(rets) // 5))
        if window > 1:
            kernel = np.ones(window) / window
            ax.plot(steps[window - 1:], np.convolve(rets, kernel, mode="valid"),
                    color="tab:blue", lw=1.5, label=f"moving average ({window} episodes)")
    if progress_rows:
        steps = np.array([r["step"] for r in progress_rows], dtype=float)
        mean = np.array([r["eval_mean_return"] for r in progress_rows], dtype=float)
        std = np.array([r["eval_std_return"] for r in progress_rows], dtype=float)
        ax.plot(steps, mean, "o-", color="tab:orange", ms=3, label="evaluation mean")
        ax.fill_between(steps, mean - std, mean + std, color="tab:orange", alpha=0.2,
                        label="evaluation +- std")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    if has_rec:
        rows = [r for r in progress_rows if is_number(r.get("eval_recovered_fraction"))]
        axes[1].plot([r["step"] for r in rows], [r["eval_recovered_fraction"] for r in rows],
                     "o-", color="tab:green", ms=3)
        axes[1].set_ylabel("recovered fraction (eval)")
        axes[1].set_ylim(-0.05, 1.05)
        axes[1].grid(alpha=0.3)
    axes[-1].set_xlabel("environment steps")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    atomic_write_bytes(path, buffer.getvalue())
