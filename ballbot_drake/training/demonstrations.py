"""Demonstrations: the library controller's recoveries cloned into a
residual actor (behaviour cloning), a policy of its own and the start of a
training run.

The residual is on the LQR with the ball's position free
(``controller.residual_base: lqr_free``, ``controllers/lqr_free.py``), not
on the LQR about the origin: the library's recoveries run the ball up to a
metre and hold it there, which a residual on an LQR pulling the ball home
cannot undo without seeing the ball's position, which the actor does not
(docs/training.md, "Demonstrations", has the measurement).

- ``LibraryTeacher``: the library's choice and command as a function of the
  planar state with the ball's position free (``LibraryPolicy``: the LQR
  about the nearest anchor inside its exit level, else the plan image and
  time of least cost-to-go and the TVLQR's command there, chosen afresh at
  every call), minus the position-free LQR's command.  Zero where the
  library would be in its LQR mode, and a function of what the actor
  observes (tilt, tilt rate, the ball's speed).
- ``collect`` runs ``BallbotRecovery-v0`` on such a config from given tilts
  and records at each env step the observation and the teacher's residual
  as the action (the env's frame and units, ``action_for_residual``,
  clipped to [-1, 1]); the env executes the label plus Gaussian noise of
  ``noise_sigma`` (DART, Laskey et al. 2017: states beside the teacher's
  path, labelled by it).  What the clone inherits from the env: the
  residual is held for 20 ms on top of the base at the balance period.
- ``clone`` fits an ``Actor`` to the pairs by least squares (Adam,
  minibatches, one thread); ``clone_to_folder`` (``ballbot library clone``)
  writes the data, the clone as a policy file and the fit's losses.
  ``train.init_policy`` starts a run from it
  (``training/configs/map_task_free.yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import Config


@dataclass
class Demonstrations:
    """Observations (normalised, N x 7), actions (N x 2, in [-1, 1]), and per
    episode its start and outcome."""

    obs: np.ndarray
    actions: np.ndarray
    starts: list[tuple[float, float]]
    recovered: list[bool]

    def save(self, path) -> None:
        """An .npz file, written atomically."""
        import io

        from ..policy_file import atomic_write_bytes

        data = io.BytesIO()
        np.savez_compressed(data, obs=self.obs, actions=self.actions,
                            starts=np.array(self.starts, float).reshape(-1, 2),
                            recovered=np.array(self.recovered, bool))
        atomic_write_bytes(Path(path), data.getvalue())


def demonstration_starts(n: int, beta_range_deg=(6.0, 18.0), seed: int = 0):
    """n tilts: alpha uniform on the circle, beta uniform in the range."""
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(0.0, 360.0)), float(rng.uniform(*beta_range_deg)))
            for _ in range(n)]


class LibraryTeacher:
    """The library controller's choice and command as a function of the
    planar state alone, the ball's position free (``LibraryPolicy``): the LQR
    about the nearest anchor while its cost-to-go is below the library's exit
    level, else the plan image and time of least cost-to-go (``choose``) and
    its TVLQR command there, chosen afresh at every call.  ``residual`` is
    that command minus the position-free LQR's (``lqr.position_free_gain``),
    zero in the LQR's region: a function of what the actor observes (the
    tilt, its rate and the ball's speed), for a compound on
    ``controller.residual_base: lqr_free``."""

    def __init__(self, config: Config, plans: str | None = None):
        from ..controllers.library import LibraryPolicy, load_library

        self.policy = LibraryPolicy(config, load_library(plans, config))

    def command(self, x8) -> np.ndarray:
        pol = self.policy
        x8 = np.asarray(x8, float)
        if pol.lqr_free_value(x8) <= pol.lqr_exit_level:
            return np.array(pol.lqr_command(x8, pol.lqr_anchor(x8)))
        c = pol.choose(x8)
        return np.array(pol.command(c.image, pol.point_time(c.image, c.point), x8, c.offset,
                                    c.perp_offset))

    def residual(self, x8) -> np.ndarray:
        """rad/s (sagittal, coronal), on top of the position-free LQR."""
        pol = self.policy
        x8 = np.asarray(x8, float)
        return self.command(x8) - np.array(pol.lqr_command(x8, pol.lqr_anchor(x8)))


def collect(config: Config, starts, noise_sigma: float = 0.1, seed: int = 0,
            plans: str | None = None, progress: bool = True) -> Demonstrations:
    """The library's residual along its recoveries from ``starts`` (see the
    module doc), in ``BallbotRecovery-v0`` built on ``config``."""
    from ..gym_env import BallbotRecoveryEnv

    if config.controller.residual_base != "lqr_free":
        raise ValueError("demonstrations are a residual on the position-free LQR: "
                         "give a config with controller.residual_base: lqr_free "
                         f"(this one has {config.controller.residual_base!r})")
    env = BallbotRecoveryEnv(config)
    teacher = LibraryTeacher(config, plans)
    rng = np.random.default_rng(seed)
    obs_rows, act_rows, recovered = [], [], []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(starts), desc="demonstrations", unit="episode")
    for alpha, beta in starts:
        obs, info = env.reset(options={"alpha_deg": alpha, "beta_deg": beta})
        done = False
        while not done:
            residual = teacher.residual(env.planar_state())
            label = np.clip(env.action_for_residual(residual), -1.0, 1.0)
            obs_rows.append(obs)
            act_rows.append(label)
            act = np.clip(label + noise_sigma * rng.standard_normal(2), -1.0, 1.0)
            obs, _, terminated, truncated, info = env.step(act)
            done = terminated or truncated
        recovered.append(bool(info["recovered"]) and not info.get("fell"))
        if bar is not None:
            bar.update()
            bar.set_postfix(recovered=f"{sum(recovered)}/{len(recovered)}")
    if bar is not None:
        bar.close()
    env.close()
    return Demonstrations(np.array(obs_rows, np.float32), np.array(act_rows, np.float32),
                          [tuple(s) for s in starts], recovered)


def clone(demos: Demonstrations, hidden_sizes=(64, 64), layer_norm: bool = True,
          obs_clip: float | None = 5.0, epochs: int = 200, batch_size: int = 256,
          lr: float = 1e-3, seed: int = 0, validation: float = 0.1):
    """An ``Actor`` fitted to the demonstrations by least squares; returns it
    with the losses per epoch (train, validation: the last ``validation``
    share of the samples, which are the last episodes', held out)."""
    import torch

    torch.manual_seed(seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a small network: threads only contend (as train.torch_threads)
    try:
        return _fit(demos, hidden_sizes, layer_norm, obs_clip, epochs, batch_size, lr, seed,
                    validation)
    finally:
        torch.set_num_threads(threads)


def _fit(demos, hidden_sizes, layer_norm, obs_clip, epochs, batch_size, lr, seed, validation):
    import torch

    from ..networks import Actor

    obs = torch.as_tensor(demos.obs, dtype=torch.float32)
    act = torch.as_tensor(demos.actions, dtype=torch.float32)
    n_val = int(math.floor(len(obs) * validation))
    train_obs, train_act = obs[: len(obs) - n_val], act[: len(obs) - n_val]
    val_obs, val_act = obs[len(obs) - n_val:], act[len(obs) - n_val:]
    actor = Actor(obs.shape[1], act.shape[1], tuple(hidden_sizes), layer_norm, obs_clip)
    optimiser = torch.optim.Adam(actor.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)
    losses = []
    for _ in range(epochs):
        order = torch.randperm(len(train_obs), generator=generator)
        total = 0.0
        for i in range(0, len(order), batch_size):
            idx = order[i:i + batch_size]
            loss = torch.mean((actor(train_obs[idx]) - train_act[idx]) ** 2)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(idx)
        with torch.no_grad():
            val = float(torch.mean((actor(val_obs) - val_act) ** 2)) if n_val else math.nan
        losses.append((total / max(len(train_obs), 1), val))
    return actor, losses


def clone_to_folder(config: Config, out, episodes: int, beta_range_deg, noise_sigma: float,
                    epochs: int, seed: int, progress: bool = True,
                    config_path: str | None = None) -> dict:
    """``ballbot library clone``: demonstrations, the fit, and in ``out``
    policy.pt / policy.json (the clone), demonstrations.npz and clone.png;
    returns the summary that policy.json also holds."""
    import json
    import time
    from types import SimpleNamespace

    import gymnasium as gym

    from ..gym_env import ENV_ID
    from ..policy_file import atomic_write_bytes, save_policy
    from .policy_io import git_commit

    out = Path(out)
    start = time.perf_counter()
    demos = collect(config, demonstration_starts(episodes, beta_range_deg, seed), noise_sigma,
                    seed, progress=progress)
    collected = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    demos.save(out / "demonstrations.npz")  # before the fit: minutes of episodes kept
    actor, losses = clone(demos, epochs=epochs, seed=seed)
    summary = {
        "source": "ballbot library clone", "config": config_path,
        "episodes": episodes, "beta_range_deg": list(beta_range_deg),
        "noise_sigma": noise_sigma, "epochs": epochs, "seed": seed,
        "samples": int(len(demos.obs)),
        "demonstrations_recovered": int(sum(demos.recovered)),
        "clipped_share": float(np.mean(np.abs(demos.actions) >= 1.0)),
        "train_mse": losses[-1][0], "validation_mse": losses[-1][1],
        "collect_s": round(collected, 1),
        "fit_s": round(time.perf_counter() - start - collected, 1),
        "git_commit": git_commit(),
    }
    holder = SimpleNamespace(action_space=gym.spaces.Box(-1.0, 1.0, shape=(2,)),
                             spec=SimpleNamespace(id=ENV_ID), config=config)
    save_policy(out / "policy.pt", actor, holder, summary)
    atomic_write_bytes(out / "policy.json", (json.dumps(summary, indent=2) + "\n").encode())
    _plot_losses(losses, out / "clone.png")
    return summary


def _plot_losses(losses, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    epochs = np.arange(1, len(losses) + 1)
    ax.semilogy(epochs, [a for a, _ in losses], label="fit")
    ax.semilogy(epochs, [b for _, b in losses], label="held out")
    ax.set_xlabel("epoch")
    ax.set_ylabel("mean squared error (action units)")
    ax.set_title("the library's residual, cloned")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
