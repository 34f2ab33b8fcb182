"""Training throughput on BallbotRecovery-v0: our DDPG against SB3's.

    python benchmarks/train_speed.py [--steps 3000] [--rounds 5]

Prints, in one run on this machine:
  - one DDPG update's time, with autograd and with the written-out backward
    pass (``ddpg.explicit_backward``), for these networks and paper.yaml's;
  - the environment's own step rate (no learning), at zero action and with
    the training's exploration noise (sigma 0.2), a ceiling for training;
  - our DDPG's training throughput, environment steps per second with its
    updates (the paper's hyperparameters: 64x64 networks, batch 128, 0.5
    gradient steps per environment step, after ``learning_starts``), as
    paper.yaml runs it and with paper_fast.yaml's speed options (fused Adam,
    the explicit backward pass, the env stepped in its own process on a CPU
    of its own, with tcmalloc, while the agent learns);
  - SB3's DDPG with the same hyperparameters (its MlpPolicy has no layer
    norm, so ours runs without it here too; the action joins the critic at
    its input, as in SB3), with one torch thread, with torch's default
    threads, with one thread kept to one CPU (as ours keeps its loop), and,
    as ours simulates with tcmalloc, with one thread and tcmalloc, on any
    CPU and on one (in a process of its own, which preloads it).
Throughput is measured over the steps after learning starts, so updates are
included.  The machine's speed drifts by tens of percent over minutes, so
ours (paper_fast.yaml) and SB3 run back to back in rounds; each round's
ratio takes the best of SB3's runs in it (which favours SB3), and the
median over rounds is the figure (docs/benchmarks.md has the results).
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import ballbot_drake.gym_env  # noqa: F401  (registers BallbotRecovery-v0)
from ballbot_drake.allocator import find_library, loaded, preloaded
from ballbot_drake.training.config import DDPGConfig, load_training_config
from ballbot_drake.training.ddpg import DDPG
from ballbot_drake.training.loop import train
from ballbot_drake.training.replay import ReplayBuffer

ENV = "BallbotRecovery-v0"


def env_rate(steps: int, sigma: float = 0.0) -> float:
    """Zero actions (the LQR alone), or Gaussian ones of std sigma (the
    exploration noise of training, which makes the contacts harder)."""
    env = gym.make(ENV)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start, n = time.perf_counter(), 0
    while n < steps:
        action = np.clip(rng.normal(0.0, sigma, 2), -1.0, 1.0) if sigma else np.zeros(2)
        _, _, terminated, truncated, _ = env.step(action)
        n += 1
        if terminated or truncated:
            env.reset(seed=n)
    return n / (time.perf_counter() - start)


def ours_config(steps: int, learning_starts: int, fast: bool = False):
    """paper.yaml as timed here: SB3's network layout, no blend (SB3's DDPG
    has none, and the speed options refuse it), and with ``fast`` the
    speed options of paper_fast.yaml."""
    overrides = {
        "env_id": ENV, "env_config": str(Path(__file__).with_name("bench_env.yaml")),
        "ddpg.layer_norm": False, "ddpg.critic_action_layer": 0, "ddpg.wedge_blend": False,
        "ddpg.learning_starts": learning_starts, "ddpg.warmup_steps": learning_starts,
        "ddpg.critic_burn_in_steps": 0, "train.total_steps": learning_starts + steps,
        "train.eval_every": 500, "train.checkpoint_every": 10**9, "train.seed": 0,
        "ddpg.fused_adam": fast, "ddpg.explicit_backward": fast,
        "train.async_env": fast, "train.pin_cpus": fast,
        "train.env_allocator": "tcmalloc" if fast else "system",
    }
    return load_training_config(Path(__file__).parents[1] / "training/configs/paper.yaml",
                                overrides)


def ours_rate(steps: int, learning_starts: int, fast: bool = False) -> float:
    """Steps/s after learning starts, from the loop's own clock (which leaves
    out evaluations, every 500 steps on one tilt, and the logging at episode
    ends, a few microseconds a step)."""
    config = ours_config(steps, learning_starts, fast)
    with tempfile.TemporaryDirectory() as run_dir:
        train(config, run_dir, progress=False)
        with open(Path(run_dir) / "progress.csv") as f:
            rows = [(int(r["step"]), float(r["steps_per_s"])) for r in csv.DictReader(f)]
        ran_with = json.loads((Path(run_dir) / "policy.json").read_text())["env_allocator"]
    wanted = config.train.env_allocator if find_library(config.train.env_allocator) else "system"
    if ran_with != wanted:
        raise RuntimeError(f"our env process ran with {ran_with}, not {wanted}")
    # Each row's rate covers the steps since the row before it (500; both
    # step counts are multiples of 500, so none straddles learning_starts).
    steps_and_times = [(step - before, (step - before) / rate)
                       for (before, _), (step, rate) in zip(rows, rows[1:])
                       if before >= learning_starts]
    return sum(n for n, _ in steps_and_times) / sum(t for _, t in steps_and_times)


def in_child(allocator: str, *args: str) -> float:
    """Runs ``train_speed.py --child ARGS`` in a process that preloads
    ``allocator`` and returns the rate it prints."""
    with preloaded(allocator):
        done = subprocess.run([sys.executable, __file__, "--child", *args],
                              capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"train_speed.py --child {' '.join(args)} failed:\n{done.stderr}")
    kind, rate = done.stdout.strip().splitlines()[-1].split()
    if kind != allocator:
        raise RuntimeError(f"the child ran with {kind}, not {allocator}")
    return float(rate)


def sb3_rate(steps: int, learning_starts: int, threads: int | None,
             pin: bool = False, allocator: str = "system") -> float:
    """``pin``: the process kept to one CPU for the run, as ours pins its loop.
    ``allocator`` other than "system": in a child process that preloads it."""
    if allocator != "system":
        return in_child(allocator, "sb3", str(steps), str(learning_starts), str(threads),
                        str(int(pin)))
    affinity = os.sched_getaffinity(0) if pin else None
    if pin:
        os.sched_setaffinity(0, {max(affinity)})
    try:
        return _sb3_rate(steps, learning_starts, threads)
    finally:
        if pin:
            os.sched_setaffinity(0, affinity)


def _sb3_rate(steps: int, learning_starts: int, threads: int | None) -> float:
    # (optional: Stable-Baselines3 is needed for this comparison alone)
    from stable_baselines3 import DDPG
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    if threads is not None:
        torch.set_num_threads(threads)

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == learning_starts:
                self.model._bench_t0 = time.perf_counter()
            return True

    env = gym.make(ENV)
    model = DDPG("MlpPolicy", env, learning_rate=1e-4, buffer_size=50_000,
                 learning_starts=learning_starts, batch_size=128, tau=0.001, gamma=0.99,
                 train_freq=2, gradient_steps=1,
                 action_noise=NormalActionNoise(np.zeros(2), 0.2 * np.ones(2)),
                 policy_kwargs={"net_arch": [64, 64]}, seed=0, verbose=0)
    model.learn(total_timesteps=learning_starts + steps, callback=Clock())
    return steps / (time.perf_counter() - model._bench_t0)


def update_ms(layer_norm: bool, repeats: int = 30, per_repeat: int = 20) -> dict:
    """Milliseconds per DDPG update (one torch thread), autograd and the
    written-out backward pass, timed in alternation on the same minibatches."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _update_ms(layer_norm, repeats, per_repeat)
    finally:
        torch.set_num_threads(threads)


def _update_ms(layer_norm: bool, repeats: int, per_repeat: int) -> dict:
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(10_000, 7, 2, np.random.default_rng(0))
    for _ in range(5000):
        buffer.add(rng.normal(size=7), rng.uniform(-1, 1, 2), rng.normal(),
                   rng.normal(size=7), False)
    variants = {"autograd, Adam": {}, "autograd, fused Adam": {"fused_adam": True},
                "explicit backward, fused Adam": {"fused_adam": True,
                                                  "explicit_backward": True}}
    agents = {name: DDPG(7, 2, -np.ones(2), np.ones(2), DDPGConfig(
        layer_norm=layer_norm, critic_action_layer=1 if layer_norm else 0, **options))
        for name, options in variants.items()}
    times = {name: [] for name in agents}
    for _ in range(repeats):
        batches = [buffer.sample(128) for _ in range(per_repeat)]
        for name, agent in agents.items():
            start = time.perf_counter()
            for batch in batches:
                agent.update(batch)
            times[name].append((time.perf_counter() - start) / per_repeat * 1e3)
    return {name: float(np.median(t)) for name, t in times.items()}


def child(args: list[str]) -> None:
    """``--child sb3 STEPS LEARNING_STARTS THREADS PIN`` or ``--child env STEPS
    SIGMA``: prints this process's allocator and the rate."""
    if args[0] == "sb3":
        steps, starts, threads, pin = (int(a) for a in args[1:])
        rate = sb3_rate(steps, starts, threads, bool(pin))
    else:
        rate = env_rate(int(args[1]), float(args[2]))
    print(loaded(), rate)


def main():
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2:])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="timed steps per run")
    if loaded() != "system":
        parser.error(f"this process runs with {loaded()}: run it without preloading an "
                     "allocator, which the runs with the system's malloc would inherit (the "
                     "script preloads tcmalloc where it measures it)")
    parser.add_argument("--learning-starts", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=5,
                        help="rounds of ours (paper_fast.yaml) against SB3, back to back")
    args = parser.parse_args()
    if (args.steps < 500 or args.steps % 500 or args.learning_starts < 500
            or args.learning_starts % 500 or args.rounds < 1):
        parser.error("--steps and --learning-starts must be positive multiples of 500 (our "
                     "loop's rate is logged every 500 steps), and --rounds at least 1")
    n, start = args.steps, args.learning_starts
    for layer_norm, label in ((False, "as timed below (no layer norm)"),
                              (True, "paper.yaml's networks (layer norm)")):
        print(f"one update, {label}, ms: " + ", ".join(
            f"{name} {ms:.2f}" for name, ms in update_ms(layer_norm).items()), flush=True)
    default_threads = torch.get_num_threads()
    sb3_names = {"SB3 DDPG (1 torch thread)": (1, False),
                 f"SB3 DDPG ({default_threads} torch threads)": (default_threads, False)}
    pinning = hasattr(os, "sched_setaffinity")
    if pinning:
        sb3_names["SB3 DDPG (1 thread, one CPU)"] = (1, True)
    env_names = {"environment alone (noise 0.2)": "system"}
    tcmalloc = find_library("tcmalloc") is not None
    if tcmalloc:
        sb3_names["SB3 DDPG (1 thread, tcmalloc)"] = (1, False, "tcmalloc")
        if pinning:
            sb3_names["SB3 DDPG (1 thread, one CPU, tcmalloc)"] = (1, True, "tcmalloc")
        env_names["environment alone (noise 0.2, tcmalloc)"] = "tcmalloc"
    else:
        print("tcmalloc not found (apt-get install libtcmalloc-minimal4): ours and SB3 run "
              "with the system's malloc", flush=True)
    rates = {name: [] for name in ("ours (paper_fast.yaml)", *sb3_names, *env_names)}
    ratios = []
    for r in range(args.rounds):
        rates["ours (paper_fast.yaml)"].append(ours_rate(n, start, fast=True))
        for name, options in sb3_names.items():
            rates[name].append(sb3_rate(n, start, *options))
        for name, allocator in env_names.items():  # what ours could reach at most
            rates[name].append(env_rate(n, 0.2) if allocator == "system"
                               else in_child(allocator, "env", str(n), "0.2"))
        best_sb3 = max(rates[name][-1] for name in sb3_names)
        ratios.append(rates["ours (paper_fast.yaml)"][-1] / best_sb3)
        print(f"round {r + 1}/{args.rounds}: " + ", ".join(
            f"{name} {rate[-1]:.1f}" for name, rate in rates.items())
            + f"; ratio {ratios[-1]:.2f}", flush=True)
    once = {"environment alone (zero action)": env_rate(n),
            "ours (paper.yaml)": ours_rate(n, start)}
    sb3_median = max(np.median(rates[name]) for name in sb3_names)
    print(f"\nBallbotRecovery-v0, {n} timed steps a run, steps/s (median and range "
          f"over {args.rounds} rounds)")
    for name, rate in rates.items():
        print(f"  {name:<40} {np.median(rate):7.1f}  ({min(rate):.1f}-{max(rate):.1f})")
    for name, rate in once.items():
        print(f"  {name:<40} {rate:7.1f}  (once, after the rounds)")
    print(f"  ours (paper_fast.yaml) / best SB3 of its round: median {np.median(ratios):.2f}x "
          f"(rounds: {', '.join(f'{x:.2f}' for x in ratios)}) (target >= 1.5x)")
    print(f"  ours (paper.yaml) / best SB3 median: {once['ours (paper.yaml)'] / sb3_median:.2f}x")


if __name__ == "__main__":
    main()
