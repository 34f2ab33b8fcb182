"""What a run keeps on disk to resume: checkpoint.pt (save, load, the checks
before a resume) and the loop's counters (``RunState``); the policy files are
``policy_io``'s.

A checkpoint is a ``torch.save`` of a plain dict (``torch.load(...,
weights_only=True)`` reads it): format, version, the TrainingConfig, the
agent, the replay buffer, every random generator's state, the loop's
counters (``RunState``), the latest losses and the logs' rows.  Every file
is written atomically (a temporary file, then a rename): a run killed while
writing keeps the previous file whole.
"""

import dataclasses
import random
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from ballbot_drake.params import ConfigError
from ballbot_drake.policy_file import atomic_torch_save
from ballbot_drake.training.algorithms import algorithm_class
from ballbot_drake.training.config import TrainingConfig, config_from_dict, config_to_dict
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.typed_yaml import short_error

CHECKPOINT = "checkpoint.pt"
CHECKPOINT_FORMAT = "ballbot-drake-checkpoint"
CHECKPOINT_VERSION = 1
ACTORS_DIR = "actors"  # train.keep_evaluated_actors: every evaluated actor
# What --force removes from a run folder before a new run (the logs are
# rewritten; tensorboard/ and ACTORS_DIR go too).
RUN_FILES = (CHECKPOINT, "policy.pt", "policy.json", "best_policy.pt", "best_policy.json")


# --------------------------------------------------------------------------
# The loop's state


@dataclass
class RunState:
    """The loop's own state (the checkpoint's "counters" and "losses")."""

    step: int = 0  # environment steps taken
    episodes_started: int = 0  # episode k is reset with seed + k
    episodes_done: int = 0
    update_credit: float = 0.0  # fractional updates owed (gradient_steps_per_env_step)
    wall_before: float = 0.0  # wall time of the run before this session
    best_score: tuple[float, float] | None = None  # EvalResult.score() of best_policy.pt
    losses: dict = field(default_factory=dict)  # the latest update's
    clock_start: float = 0.0  # time.perf_counter() at this session's start

    def start_clock(self) -> None:
        self.clock_start = time.perf_counter()

    def wall_time(self) -> float:
        """Seconds of wall time of the run, all sessions together."""
        return self.wall_before + time.perf_counter() - self.clock_start

    def counters(self) -> dict:
        return {"step": self.step, "episodes_started": self.episodes_started,
                "episodes_done": self.episodes_done, "update_credit": self.update_credit,
                "wall_time": self.wall_time(),
                "best_score": None if self.best_score is None else list(self.best_score)}

    @classmethod
    def from_checkpoint(cls, saved: dict) -> "RunState":
        c = saved["counters"]
        return cls(step=c["step"], episodes_started=c["episodes_started"],
                   episodes_done=c["episodes_done"], update_credit=c["update_credit"],
                   wall_before=c["wall_time"],
                   best_score=(tuple(c["best_score"]) if c.get("best_score") is not None
                               else None),
                   losses=dict(saved["losses"]))


# --------------------------------------------------------------------------
# Random generators


def rng_states(env: gym.Env) -> dict:
    np_state = np.random.get_state(legacy=False)
    np_state["state"]["key"] = np_state["state"]["key"].tolist()
    return {
        "python": random.getstate(),
        "numpy_global": np_state,
        "torch": torch.get_rng_state(),
        "action_space": env.action_space.np_random.bit_generator.state,
    }


def set_rng_states(states: dict, env: gym.Env) -> None:
    random.setstate(states["python"])
    np_state = dict(states["numpy_global"])
    np_state["state"] = dict(np_state["state"])
    np_state["state"]["key"] = np.asarray(np_state["state"]["key"], dtype=np.uint32)
    np.random.set_state(np_state)
    torch.set_rng_state(states["torch"])
    env.action_space.np_random.bit_generator.state = states["action_space"]


# --------------------------------------------------------------------------
# Checkpoints


def save_checkpoint(path: Path, config: TrainingConfig, agent, buffer, env: gym.Env,
                    state: RunState, logs: dict, extra: dict | None = None) -> None:
    """Everything the run needs to go on: ``logs`` is ``RunLogs.rows``;
    ``extra``: more entries (the curriculum's "curriculum", when it is on)."""
    atomic_torch_save({
        "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
        "config": config_to_dict(config),
        "agent": agent.state_dict(),
        "buffer": buffer.state_dict(),
        "rng": rng_states(env),
        "counters": state.counters(),
        "losses": dict(state.losses),
        "logs": logs,
        **(extra or {}),
    }, path)


def read_checkpoint(path: Path) -> dict:
    """Loads a checkpoint (weights_only) and checks its format."""
    path = Path(path)
    if not path.is_file():
        raise TrainingError(f"no checkpoint to resume from: {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise TrainingError(f"cannot read checkpoint {path}: {short_error(err)}") from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise TrainingError(f"{path} is not a ballbot-drake training checkpoint")
    if data.get("version") != CHECKPOINT_VERSION:
        raise TrainingError(f"{path} has checkpoint version {data.get('version')!r}; "
                            f"this code reads version {CHECKPOINT_VERSION}")
    return data


def restore(saved: dict, agent, buffer, env: gym.Env) -> RunState:
    """The agent, the buffer and the random generators as ``saved`` has them;
    returns the loop's state."""
    agent.load_state_dict(saved["agent"])
    buffer.load_state_dict(saved["buffer"])
    set_rng_states(saved["rng"], env)
    return RunState.from_checkpoint(saved)


def checkpoint_config(run_dir) -> TrainingConfig:
    """The configuration stored in ``run_dir/checkpoint.pt``."""
    data = read_checkpoint(Path(run_dir) / CHECKPOINT)
    try:
        return config_from_dict(data["config"])
    except ConfigError as err:
        raise TrainingError(f"checkpoint config: {err}") from None


def check_resume_config(config: TrainingConfig, saved: TrainingConfig) -> None:
    """What defines the run (env, algorithm and its hyper-parameters, task,
    seeds) must not change on resume (the curriculum may)."""
    if config.env_id != saved.env_id:
        raise TrainingError(f"--resume: env '{config.env_id}' differs from the checkpoint's "
                            f"'{saved.env_id}'")
    if config.env_config != saved.env_config:
        raise TrainingError(f"--resume: env_config '{config.env_config}' differs from the "
                            f"checkpoint's '{saved.env_config}'")
    if config.algorithm != saved.algorithm:
        raise TrainingError(f"--resume: algorithm '{config.algorithm}' differs from the "
                            f"checkpoint's '{saved.algorithm}'")
    section = algorithm_class(saved.algorithm).config_section
    for f in dataclasses.fields(getattr(saved, section)):
        new = getattr(getattr(config, section), f.name)
        old = getattr(getattr(saved, section), f.name)
        if new != old:
            raise TrainingError(f"--resume: {section}.{f.name} is {new!r}, the checkpoint's "
                                f"is {old!r}; a resumed run keeps the agent's settings")
    for f in dataclasses.fields(saved.task):
        new, old = getattr(config.task, f.name), getattr(saved.task, f.name)
        if new != old:
            raise TrainingError(f"--resume: task.{f.name} is {new!r}, the checkpoint's is "
                                f"{old!r}; a resumed run keeps its task (the replay buffer "
                                "holds its rewards)")
    for name in ("seed", "eval_seed"):
        new, old = getattr(config.train, name), getattr(saved.train, name)
        if new != old:
            raise TrainingError(f"--resume: train.{name} is {new!r}, the checkpoint's is "
                                f"{old!r}")


def starting_checkpoint(config: TrainingConfig, run_dir: Path, *, resume: bool,
                        force: bool) -> dict | None:
    """The checkpoint a run resumes from (None: a new run), once it is sure the
    run can start: nothing is written before this passes."""
    ckpt_path = run_dir / CHECKPOINT
    if resume:
        saved = read_checkpoint(ckpt_path)
        check_resume_config(config, config_from_dict(saved["config"]))
        if saved["counters"]["step"] >= config.train.total_steps:
            raise TrainingError(f"the checkpoint is already at step {saved['counters']['step']}"
                                f"; ask for more than that with --steps")
        return saved
    if ckpt_path.exists() and not force:
        raise TrainingError(f"{run_dir} already holds a run ({CHECKPOINT}); use --resume to "
                            "continue it or --force to overwrite it")
    return None


def clear_run_dir(run_dir: Path) -> None:
    """--force: the previous run's checkpoint, policies and tensorboard/ go."""
    if run_dir.exists():
        for name in RUN_FILES:
            (run_dir / name).unlink(missing_ok=True)
        shutil.rmtree(run_dir / "tensorboard", ignore_errors=True)
        shutil.rmtree(run_dir / ACTORS_DIR, ignore_errors=True)
