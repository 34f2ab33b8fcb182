"""The DDPG training loop, its evaluation, checkpoints and logs.

``train(config, run_dir)`` reads top to bottom like CleanRL's
ddpg_continuous_action.py:

1. build the environments (a training one and a separate evaluation one);
2. seed everything from ``config.train.seed``;
3. build the agent and the replay buffer (or restore them from a checkpoint);
4. loop over environment steps: act (warm-up action or actor + noise), step,
   store, update (``gradient_steps_per_env_step`` updates per step, after
   ``learning_starts`` steps), evaluate every ``eval_every`` steps, and at
   an episode end log it and maybe checkpoint;
5. write the final checkpoint, ``policy.pt`` and ``policy.json``.

With ``train.async_env`` step 4 is pipelined: the env's own process takes
the step and computes its action (``remote_env``), the loop sends each
step's orders one step ahead and does the updates meanwhile.

After every evaluation that beats the best so far (recovered fraction first,
mean return to break ties; mean return alone for envs without "recovered"),
the actor is also written to ``best_policy.pt`` and ``best_policy.json``.

Reproducibility: episode k of the run (k = 0, 1, ...) is reset with
``seed + k``; every random number comes from a generator whose state is in
the checkpoint.  Checkpoints are taken at episode ends, so a run resumed from
one continues exactly as if it had not stopped.

Ctrl-C: the loop finishes the environment step (and its updates) in hand,
saves a checkpoint and raises KeyboardInterrupt (a second Ctrl-C stops at
once).  The SIGINT handler that does this is put in place over any Python
handler for the run and the previous one put back after it (``_StopRequest``);
a process that ignores SIGINT keeps ignoring it.  That checkpoint, like the
final one of a run whose last episode was cut by the step budget, is
mid-episode: a run resumed from it starts a new episode (the next seed); the
transitions already stored are kept.

Evaluation is deterministic (no noise) on a fixed set of episodes, before
the first step (the untrained actor, whose output is near zero: for a
residual environment, the base controller alone) and every ``eval_every``
steps: eval
episode i is reset with ``eval_seed + i`` and, where the environment has an
attribute ``eval_reset_options`` (a list of dicts), with
``options=eval_reset_options[i]``; then exactly that many episodes are run.
When the final ``info`` of an episode has a boolean "recovered", the
recovered fraction is reported.

Files in the run folder: checkpoint.pt, progress.csv (one row per
evaluation), episodes.csv (one row per training episode), learning_curve.png,
policy.pt, policy.json, and tensorboard/ when torch.utils.tensorboard imports.
"""

import csv
import dataclasses
import io
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from ballbot_drake.allocator import loaded as loaded_allocator
from ballbot_drake.params import ConfigError, load_config
from ballbot_drake.training.config import (
    TrainingConfig,
    config_from_dict,
    config_to_dict,
)
from ballbot_drake.training.ddpg import DDPG, numpy_actor
from ballbot_drake.training.policy_io import atomic_torch_save, atomic_write, save_policy
from ballbot_drake.training.remote_env import SubprocessEnv, allowed_cpus
from ballbot_drake.training.replay import ReplayBuffer
from ballbot_drake.typed_yaml import short_error

CHECKPOINT = "checkpoint.pt"
CHECKPOINT_FORMAT = "ballbot-drake-checkpoint"
CHECKPOINT_VERSION = 1


class TrainingError(Exception):
    """A problem the user can fix (bad env id, missing checkpoint, ...): one line."""


# --------------------------------------------------------------------------
# Environments


def make_env(env_id: str, env_config: str = "", remote: bool = False,
             cpu: int | None = None, allocator: str = "system") -> gym.Env:
    """gymnasium.make(env_id), with a clear TrainingError for what DDPG cannot use.

    ``env_config``: a project parameter file for the Ballbot envs ("" = defaults).
    ``remote``: build it in a child process (``SubprocessEnv``, for
    ``train.async_env``), kept on CPU ``cpu`` if given, with malloc
    ``allocator`` (``train.env_allocator``).
    """
    kwargs = {}
    if env_config:
        if not env_id.startswith("Ballbot"):
            raise TrainingError(f"env_config is for the Ballbot environments, not '{env_id}'")
        kwargs["config"] = env_config
    if env_id.startswith("Ballbot"):
        try:
            import ballbot_drake.gym_env  # noqa: F401  (registers the Ballbot envs)
        except Exception as err:
            raise TrainingError(
                f"environment '{env_id}' needs ballbot_drake.gym_env, which failed to "
                f"import ({type(err).__name__}: {short_error(err)})") from None
    try:
        if remote:
            gym.spec(env_id)  # an unknown id fails here, before a process starts
            if env_config:
                load_config(env_config)
            env = SubprocessEnv(env_id, cpu=cpu, allocator=allocator, **kwargs)
        else:
            env = gym.make(env_id, **kwargs)
    except ConfigError as err:
        raise TrainingError(f"env_config: {short_error(err)}") from None
    except gym.error.Error as err:
        raise TrainingError(f"unknown environment id '{env_id}' ({short_error(err)})") from None
    try:
        check_spaces(env, env_id)
    except TrainingError:
        env.close()
        raise
    return env


def check_spaces(env: gym.Env, env_id: str = "") -> None:
    name = f"environment '{env_id}'" if env_id else "the environment"
    act, obs = env.action_space, env.observation_space
    if not isinstance(act, gym.spaces.Box):
        raise TrainingError(f"{name} has a {type(act).__name__} action space; DDPG needs a Box")
    if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
        raise TrainingError(f"{name} has an unbounded action space; DDPG needs finite bounds")
    if len(act.shape) != 1:
        raise TrainingError(f"{name} has actions of shape {act.shape}; DDPG needs a vector")
    if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
        raise TrainingError(f"{name} needs a 1-D Box observation space, got {obs}")


def env_attr(env: gym.Env, name: str):
    """An attribute of the env or of one of its wrappers, or None."""
    try:
        return env.get_wrapper_attr(name)
    except AttributeError:
        return None


# --------------------------------------------------------------------------
# Evaluation


@dataclass
class EvalResult:
    mean_return: float
    std_return: float
    recovered_fraction: float | None  # None when the env reports no "recovered"
    returns: list[float]
    lengths: list[int]
    nonfinite_episodes: int  # episodes ended by a NaN/inf action (count as failed)

    def summary(self) -> str:
        text = f"return {self.mean_return:.1f} +- {self.std_return:.1f}"
        if self.recovered_fraction is not None:
            text += f", recovered {self.recovered_fraction:.0%}"
        if self.nonfinite_episodes:
            text += f", {self.nonfinite_episodes} non-finite-action episode(s)"
        return text


def eval_episodes(env: gym.Env, n_episodes: int, eval_seed: int) -> list[tuple[int, dict]]:
    """The fixed evaluation set: (reset seed, reset options) for each episode."""
    options = env_attr(env, "eval_reset_options")
    if options is not None:
        return [(eval_seed + i, dict(o)) for i, o in enumerate(options)]
    return [(eval_seed + i, None) for i in range(n_episodes)]


def evaluate(act, env: gym.Env, episodes: list[tuple[int, dict]], check=None) -> EvalResult:
    """Runs ``act(obs) -> action`` (deterministic) on each (seed, options).

    An action with a NaN or inf ends its episode, which counts as failed.
    ``check``, if given, is called before each step (it may raise to stop).
    """
    returns, lengths, recovered = [], [], []
    nonfinite, reports_recovered = 0, False
    for seed, options in episodes:
        obs, info = env.reset(seed=seed, options=options)
        total, length, final_info = 0.0, 0, {}
        while True:
            if check is not None:
                check()
            action = act(obs)
            if not np.all(np.isfinite(action)):
                nonfinite += 1
                final_info = {"recovered": False}
                break
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            length += 1
            if terminated or truncated:
                final_info = info
                reports_recovered |= isinstance(info.get("recovered"), (bool, np.bool_))
                break
        returns.append(total)
        lengths.append(length)
        recovered.append(bool(final_info.get("recovered", False)))
    return EvalResult(
        mean_return=float(np.mean(returns)),
        std_return=float(np.std(returns)),
        recovered_fraction=float(np.mean(recovered)) if reports_recovered else None,
        returns=returns, lengths=lengths, nonfinite_episodes=nonfinite,
    )


# --------------------------------------------------------------------------
# Logs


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
        _atomic_write_bytes(self.path, text.getvalue().encode())


PROGRESS_FIELDS = ["step", "episodes", "wall_time", "steps_per_s", "eval_mean_return",
                   "eval_std_return", "eval_recovered_fraction", "eval_nonfinite_episodes",
                   "critic_loss", "actor_loss", "critic_l2", "q_mean", "n_updates"]
EPISODE_FIELDS = ["step", "episode", "return", "length"]


def plot_learning_curve(path: Path, episode_rows: list[dict], progress_rows: list[dict],
                        title: str = "") -> None:
    """Training returns (with a moving average) and evaluation mean +- std."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    has_rec = any(_is_number(r.get("eval_recovered_fraction")) for r in progress_rows)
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
        rows = [r for r in progress_rows if _is_number(r.get("eval_recovered_fraction"))]
        axes[1].plot([r["step"] for r in rows], [r["eval_recovered_fraction"] for r in rows],
                     "o-", color="tab:green", ms=3)
        axes[1].set_ylabel("recovered fraction (eval)")
        axes[1].set_ylim(-0.05, 1.05)
        axes[1].grid(alpha=0.3)
    axes[-1].set_xlabel("environment steps")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    _atomic_write_bytes(path, buffer.getvalue())


class _TensorBoard:
    """SummaryWriter if torch.utils.tensorboard imports, else nothing."""

    def __init__(self, log_dir: Path):
        try:
            from torch.utils.tensorboard import SummaryWriter
            self.writer = SummaryWriter(str(log_dir))
        except Exception:  # tensorboard not installed: skip silently
            self.writer = None

    def scalars(self, values: dict, step: int, prefix: str) -> None:
        if self.writer is not None:
            for key, value in values.items():
                if _is_number(value) and math.isfinite(value):
                    self.writer.add_scalar(f"{prefix}/{key}", value, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


# --------------------------------------------------------------------------
# Checkpoints


def _rng_states(env: gym.Env) -> dict:
    np_state = np.random.get_state(legacy=False)
    np_state["state"]["key"] = np_state["state"]["key"].tolist()
    return {
        "python": random.getstate(),
        "numpy_global": np_state,
        "torch": torch.get_rng_state(),
        "action_space": env.action_space.np_random.bit_generator.state,
    }


def _set_rng_states(states: dict, env: gym.Env) -> None:
    random.setstate(states["python"])
    np_state = dict(states["numpy_global"])
    np_state["state"] = dict(np_state["state"])
    np_state["state"]["key"] = np.asarray(np_state["state"]["key"], dtype=np.uint32)
    np.random.set_state(np_state)
    torch.set_rng_state(states["torch"])
    env.action_space.np_random.bit_generator.state = states["action_space"]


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


def checkpoint_config(run_dir) -> TrainingConfig:
    """The configuration stored in ``run_dir/checkpoint.pt``."""
    data = read_checkpoint(Path(run_dir) / CHECKPOINT)
    try:
        return config_from_dict(data["config"])
    except ConfigError as err:
        raise TrainingError(f"checkpoint config: {err}") from None


def _check_resume_config(config: TrainingConfig, saved: TrainingConfig) -> None:
    """What defines the run (env, agent, seeds) must not change on resume."""
    if config.env_id != saved.env_id:
        raise TrainingError(f"--resume: env '{config.env_id}' differs from the checkpoint's "
                            f"'{saved.env_id}'")
    if config.env_config != saved.env_config:
        raise TrainingError(f"--resume: env_config '{config.env_config}' differs from the "
                            f"checkpoint's '{saved.env_config}'")
    for f in dataclasses.fields(saved.ddpg):
        new, old = getattr(config.ddpg, f.name), getattr(saved.ddpg, f.name)
        if new != old:
            raise TrainingError(f"--resume: ddpg.{f.name} is {new!r}, the checkpoint's is "
                                f"{old!r}; a resumed run keeps the agent's settings")
    for name in ("seed", "eval_seed"):
        new, old = getattr(config.train, name), getattr(saved.train, name)
        if new != old:
            raise TrainingError(f"--resume: train.{name} is {new!r}, the checkpoint's is "
                                f"{old!r}")


class _StopRequest:
    """Ctrl-C (SIGINT) while training: the first sets a flag that the loop
    checks between steps; a second goes to the handler that was there before
    (Python's default raises KeyboardInterrupt) and, if that one returns,
    raises KeyboardInterrupt: a stop at once.

    Installed in the main thread over whatever Python handler is there (the
    default, a program's own, SIG_DFL), which ``restore`` puts back.  Not
    where SIGINT is ignored (SIG_IGN: the process asked not to be stopped by
    it, as a shell's background job is) or its handler was set outside Python
    (it could not be put back)."""

    def __init__(self):
        self.requested = False
        self._previous = None  # the handler to put back; None: not installed

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        previous = signal.getsignal(signal.SIGINT)
        if previous is None or previous is signal.SIG_IGN:
            return
        signal.signal(signal.SIGINT, self._handle)
        self._previous = previous

    def _handle(self, signum, frame):
        if not self.requested:
            self.requested = True
            return
        if callable(self._previous):  # not SIG_DFL
            self._previous(signum, frame)
        raise KeyboardInterrupt

    def check(self) -> None:
        if self.requested:
            raise KeyboardInterrupt

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


# --------------------------------------------------------------------------
# The loop


@dataclass
class TrainResult:
    run_dir: Path
    steps: int
    episodes: int
    wall_time: float
    final_eval: EvalResult | None
    policy_path: Path | None
    losses: dict = field(default_factory=dict)


def train(config: TrainingConfig, run_dir, *, resume: bool = False, force: bool = False,
          progress: bool = True) -> TrainResult:
    """Trains DDPG as ``config`` says, in ``run_dir``; see the module docstring.

    ``resume``: continue ``run_dir/checkpoint.pt`` up to ``train.total_steps``.
    Without it an existing checkpoint in ``run_dir`` is an error unless
    ``force``.  Raises TrainingError for problems the user can fix; on
    KeyboardInterrupt saves a checkpoint of the current state and re-raises.
    """
    from tqdm import tqdm

    d, t = config.ddpg, config.train
    run_dir = Path(run_dir)
    ckpt_path = run_dir / CHECKPOINT

    # 0. Check everything before writing anything.
    saved = None
    if resume:
        saved = read_checkpoint(ckpt_path)
        _check_resume_config(config, config_from_dict(saved["config"]))
        if saved["counters"]["step"] >= t.total_steps:
            raise TrainingError(f"the checkpoint is already at step {saved['counters']['step']}"
                                f"; ask for more than that with --steps")
    elif ckpt_path.exists() and not force:
        raise TrainingError(f"{run_dir} already holds a run ({CHECKPOINT}); use --resume to "
                            "continue it or --force to overwrite it")

    # 1. Environments: one to train in, one to evaluate in.
    # train.pin_cpus: the env's process on the last allowed CPU, the loop on
    # the first (set at the loop's start, undone at its end).
    cpus = sorted(allowed_cpus()) if t.async_env and t.pin_cpus else []
    env_cpu, loop_cpu = (cpus[-1], cpus[0]) if len(cpus) >= 2 else (None, None)
    env = make_env(config.env_id, config.env_config, remote=t.async_env, cpu=env_cpu,
                   allocator=t.env_allocator)
    eval_env = make_env(config.env_id, config.env_config)
    obs_dim = env.observation_space.shape[0]
    act_dim = env.action_space.shape[0]
    episodes_spec = eval_episodes(eval_env, t.eval_episodes, t.eval_seed)
    augment = None
    if d.symmetry_augmentation:
        augment = env_attr(env, "augment_batch")
        if augment is None:
            raise TrainingError(f"ddpg.symmetry_augmentation: environment '{config.env_id}' "
                                "offers no augment_batch")

    # 2. Seeds: one seed drives every generator.
    if t.torch_threads > 0:
        torch.set_num_threads(t.torch_threads)
    random.seed(t.seed)
    np.random.seed(t.seed % 2**32)
    torch.manual_seed(t.seed)
    env.action_space.seed(t.seed)
    buffer_seed, noise_seed = np.random.SeedSequence(t.seed).spawn(2)

    # 3. Agent and replay buffer (fresh, or as they were).
    agent = DDPG(obs_dim, act_dim, env.action_space.low, env.action_space.high, d,
                 noise_rng=np.random.default_rng(noise_seed))
    buffer = ReplayBuffer(d.buffer_size, obs_dim, act_dim, np.random.default_rng(buffer_seed))
    step = episodes_started = episodes_done = 0
    update_credit, wall_before, losses = 0.0, 0.0, {}
    best_score = None  # (recovered fraction or -inf, mean return) of best_policy.pt
    progress_rows, episode_rows = [], []
    if saved is not None:
        agent.load_state_dict(saved["agent"])
        buffer.load_state_dict(saved["buffer"])
        _set_rng_states(saved["rng"], env)
        c = saved["counters"]
        step, episodes_started, episodes_done = c["step"], c["episodes_started"], c["episodes_done"]
        update_credit, wall_before = c["update_credit"], c["wall_time"]
        best_score = tuple(c["best_score"]) if c.get("best_score") is not None else None
        losses = dict(saved["losses"])
        progress_rows, episode_rows = saved["logs"]["progress"], saved["logs"]["episodes"]
    elif force and run_dir.exists():
        for name in (CHECKPOINT, "policy.pt", "policy.json", "best_policy.pt",
                     "best_policy.json"):
            (run_dir / name).unlink(missing_ok=True)
        shutil.rmtree(run_dir / "tensorboard", ignore_errors=True)

    run_dir.mkdir(parents=True, exist_ok=True)
    progress_log = CsvLog(run_dir / "progress.csv", PROGRESS_FIELDS, progress_rows)
    episode_log = CsvLog(run_dir / "episodes.csv", EPISODE_FIELDS, episode_rows)
    tensorboard = _TensorBoard(run_dir / "tensorboard")
    start_time = time.perf_counter()

    def wall_time() -> float:
        return wall_before + time.perf_counter() - start_time

    def save_checkpoint() -> None:
        atomic_torch_save({
            "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
            "config": config_to_dict(config),
            "agent": agent.state_dict(),
            "buffer": buffer.state_dict(),
            "rng": _rng_states(env),
            "counters": {"step": step, "episodes_started": episodes_started,
                         "episodes_done": episodes_done, "update_credit": update_credit,
                         "wall_time": wall_time(),
                         "best_score": None if best_score is None else list(best_score)},
            "losses": dict(losses),
            "logs": {"progress": progress_log.rows, "episodes": episode_log.rows},
        }, ckpt_path)

    def replot() -> None:
        plot_learning_curve(run_dir / "learning_curve.png", episode_log.rows,
                            progress_log.rows, title=f"DDPG on {config.env_id}")

    def run_evaluation() -> EvalResult:
        nonlocal best_score
        result = evaluate(lambda o: agent.act(o, noise=False), eval_env, episodes_spec,
                          check=stop.check)
        row = {"step": step, "episodes": episodes_done, "wall_time": round(wall_time(), 3),
               "steps_per_s": round((step - rate_mark[0]) / max(train_time[0], 1e-9), 2),
               "eval_mean_return": result.mean_return, "eval_std_return": result.std_return,
               "eval_recovered_fraction": result.recovered_fraction,
               "eval_nonfinite_episodes": result.nonfinite_episodes,
               **losses, "n_updates": agent.n_updates}
        progress_log.append(row)
        tensorboard.scalars({k: v for k, v in row.items() if k != "step"}, step, "progress")
        replot()
        score = (-math.inf if result.recovered_fraction is None else result.recovered_fraction,
                 result.mean_return)
        if best_score is None or score > best_score:
            best_score = score
            write_policy("best_policy", evaluation=dataclasses.asdict(result),
                         selected_as="best evaluation so far (recovered fraction, then mean "
                                     "return) on the fixed evaluation set")
        postfix = {"eval": f"{result.mean_return:.1f}"}
        if result.recovered_fraction is not None:
            postfix["recovered"] = f"{result.recovered_fraction:.0%}"
        bar.set_postfix(postfix, refresh=False)
        rate_mark[0], train_time[0] = step, 0.0
        return result

    def learn(at_step: int) -> None:
        """Fractional updates per step accumulate as credit (after learning_starts)."""
        nonlocal update_credit, losses
        if at_step > d.learning_starts and buffer.size > 0:  # (async_env: one behind)
            update_credit += d.gradient_steps_per_env_step
            while update_credit >= 1.0 - 1e-9:  # 10 x 0.1 is 0.999...: still one
                losses = agent.update(buffer.sample(d.batch_size, augment))
                update_credit -= 1.0

    git_commit = _git_commit()
    # The malloc the training env's simulation actually ran with (its process's).
    env_allocator = getattr(env, "allocator", None) or loaded_allocator()

    def write_policy(stem: str, **extra) -> Path:
        """STEM.pt (the actor) and STEM.json (how it came about)."""
        meta = {"env_id": config.env_id, "config": config_to_dict(config), "seed": t.seed,
                "steps": step, "episodes": episodes_done, "wall_time": round(wall_time(), 3),
                "env_allocator": env_allocator, **extra, "git_commit": git_commit}
        path = save_policy(run_dir / f"{stem}.pt", agent, env, meta)
        _atomic_write_bytes(run_dir / f"{stem}.json",
                            (json.dumps(meta, indent=2, allow_nan=True) + "\n").encode())
        return path

    def plan_action(at_step: int) -> tuple[np.ndarray | None, np.ndarray]:
        """The normalised action of step ``at_step`` as (fixed action, None) or
        (None, noise for the actor's action): warm-up or actor + noise."""
        if at_step < d.warmup_steps and d.warmup != "actor":
            if d.warmup == "zero":  # env action 0: for a residual env, the controller alone
                base = np.clip(agent.unscale_action(np.zeros(act_dim)), -1.0, 1.0)
            else:  # "uniform"
                base = agent.unscale_action(env.action_space.sample())
            return np.clip(base + agent.noise(), -1.0, 1.0), None
        return None, agent.noise()  # warm-up "actor" too: the actor + noise

    sent_version = [None]  # the actor weights the env process has

    def send_action(at_step: int) -> None:
        """async_env: what step ``at_step`` does, to the env process."""
        unit, noise = plan_action(at_step)
        actor = None
        if unit is None and sent_version[0] != agent.actor_version:
            actor, sent_version[0] = numpy_actor(agent.actor), agent.actor_version
        env.act_async(actor, unit, noise)

    def rewind_point():
        return agent.noise.state_dict(), env.action_space.np_random.bit_generator.state

    def rewind(point) -> None:
        """Takes back the random draws made for a step that did not come."""
        agent.noise.load_state_dict(point[0])
        env.action_space.np_random.bit_generator.state = point[1]

    bar = tqdm(total=t.total_steps, initial=step, unit="step", disable=not progress,
               dynamic_ncols=True, file=sys.stderr, mininterval=0.5)
    rate_mark, train_time = [step], [0.0]  # for steps/s between evaluations
    next_checkpoint = (step // t.checkpoint_every + 1) * t.checkpoint_every
    result = None
    need_reset, obs = True, None
    sent_ahead = False  # async_env: the next step's action is already with the env
    noise_state = None  # the random states from before the draws for that step
    ep_return, ep_length = 0.0, 0
    stop = _StopRequest()
    loop_affinity = os.sched_getaffinity(0) if loop_cpu is not None else None
    try:
        stop.install()
        if loop_cpu is not None:
            os.sched_setaffinity(0, {loop_cpu})
        if step == 0:  # the untrained actor: for a residual env, the base controller
            result = run_evaluation()
        # 4. The loop over environment steps.
        while step < t.total_steps:
            stop.check()
            tick = time.perf_counter()
            if need_reset:  # Algorithm 1: a new episode, a new noise process
                obs, _ = env.reset(seed=t.seed + episodes_started)
                episodes_started += 1
                agent.noise.reset()
                need_reset, ep_return, ep_length = False, 0.0, 0

            if t.async_env:  # the simulation runs in its process while we learn
                if not sent_ahead:
                    send_action(step)
                learn(step + 1)  # the replay buffer does not hold this step yet
                sent_ahead = step + 1 < t.total_steps
                if sent_ahead:  # the env goes on to it at once, unless the episode ends
                    noise_state = rewind_point()
                    send_action(step + 1)
                unit_action, next_obs, reward, terminated, truncated, info = env.act_wait()
                if sent_ahead and (terminated or truncated):  # that step will not come
                    rewind(noise_state)
                    sent_ahead = False
            else:  # act (warm-up action or actor + noise, normalised units), step
                unit_action, noise = plan_action(step)
                if unit_action is None:
                    unit_action = agent.act_unit(obs, noise)
                next_obs, reward, terminated, truncated, info = env.step(
                    agent.scale_action(unit_action))
            step += 1
            buffer.add(obs, unit_action, float(reward), next_obs, terminated)
            obs = next_obs
            ep_return += float(reward)
            ep_length += 1
            if not t.async_env:
                learn(step)
            train_time[0] += time.perf_counter() - tick
            bar.update(1)

            if step % t.eval_every == 0:
                result = run_evaluation()

            if terminated or truncated:
                episodes_done += 1
                row = {"step": step, "episode": episodes_done, "return": ep_return,
                       "length": ep_length, **_scalar_info(info)}
                episode_log.append(row)
                tensorboard.scalars({"return": ep_return, "length": ep_length}, step, "train")
                need_reset = True
                if step >= next_checkpoint:
                    save_checkpoint()
                    next_checkpoint = (step // t.checkpoint_every + 1) * t.checkpoint_every

        # 5. The end: a last evaluation, checkpoint, policy.
        if result is None or progress_log.rows[-1]["step"] != step:
            result = run_evaluation()
        else:  # evaluated at this step, but the last episode may have ended since
            replot()
        save_checkpoint()
    except KeyboardInterrupt:
        if sent_ahead:  # the step sent ahead is abandoned (a resumed run starts anew)
            rewind(noise_state)
        save_checkpoint()
        bar.close()
        print(f"interrupted at step {step}: checkpoint saved to {ckpt_path} "
              "(a resumed run starts a new episode)", file=sys.stderr)
        raise
    finally:
        stop.restore()
        if loop_affinity is not None:
            os.sched_setaffinity(0, loop_affinity)
        bar.close()
        tensorboard.close()
        env.close()
        eval_env.close()

    policy_path = write_policy("policy", final_evaluation=dataclasses.asdict(result))
    return TrainResult(run_dir, step, episodes_done, wall_time(), result, policy_path,
                       losses=losses)


# --------------------------------------------------------------------------
# Helpers


def _scalar_info(info: dict) -> dict:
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


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    atomic_write(path, lambda f: f.write(data))


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and commit else None


