"""Training throughput on many environment workers (train.env_workers).

    python benchmarks/train_workers.py [--steps 2500] [--rounds 3] [--workers 1 2]

Trains DDPG on BallbotRecovery-v0 as training/configs/paper_fast.yaml does
(the paper's hyperparameters, 0.5 updates per environment step, fused Adam
and the written-out backward pass, tcmalloc in the env processes), with a
single evaluation tilt (benchmarks/bench_env.yaml) so that evaluations do
not dominate, and prints environment steps per second with the updates
(after ``learning_starts``, from the loop's own clock, which leaves the
evaluations out) for:

  - the single-env loop with the env in its own process (``async_env``,
    paper_fast.yaml as shipped): one env, the baseline;
  - ``--workers`` N environment workers (training/workers.py), each N.

The cases run back to back in rounds, in turned order every other round
(the machine's speed drifts by tens of percent over minutes); each ratio is
taken within a round, and the median over rounds is the figure
(docs/benchmarks.md has the results).

The training package is imported inside the functions: the workers'
processes import this script, and need not import torch for it.
"""

import argparse
import csv
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def workers_config(learning_starts: int, steps: int, workers: int, updates: float):
    """paper_fast.yaml with ``workers`` env workers (0: one env, async_env)."""
    from ballbot_drake.training.config import load_training_config

    overrides = {
        "env_config": str(Path(__file__).with_name("bench_env.yaml")),
        "ddpg.learning_starts": learning_starts, "ddpg.warmup_steps": learning_starts,
        "ddpg.critic_burn_in_steps": 0, "train.total_steps": learning_starts + steps,
        "train.eval_every": 500, "train.checkpoint_every": 10**9, "train.seed": 0,
        "train.async_env": workers == 0, "train.env_workers": workers,
        "ddpg.gradient_steps_per_env_step": updates,
    }
    return load_training_config(ROOT / "training/configs/paper_fast.yaml", overrides)


def rate(learning_starts: int, steps: int, workers: int, updates: float) -> float:
    """Steps/s after learning starts; ``workers`` 0 is the single-env loop."""
    from ballbot_drake.training.loop import train

    config = workers_config(learning_starts, steps, workers, updates)
    with tempfile.TemporaryDirectory() as run_dir:
        train(config, run_dir, progress=False)
        with open(Path(run_dir) / "progress.csv") as f:
            rows = [(int(r["step"]), float(r["steps_per_s"])) for r in csv.DictReader(f)]
    # Each row's rate covers the steps since the row before it.
    pairs = [(step - before, (step - before) / r) for (before, _), (step, r)
             in zip(rows, rows[1:]) if before >= learning_starts and r > 0]
    return sum(n for n, _ in pairs) / sum(t for _, t in pairs)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2500, help="timed steps a run")
    parser.add_argument("--learning-starts", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--updates", type=float, default=0.5,
                        help="gradient steps per env step (paper 0.5; less shows how the "
                             "collection alone scales)")
    args = parser.parse_args()
    if args.steps < 500 or args.rounds < 1 or min(args.workers) < 1:
        parser.error("--steps >= 500, --rounds >= 1, --workers >= 1")
    cases = [0] + list(args.workers)
    name = {0: "1 env (async_env)", **{n: f"{n} worker{'s' * (n > 1)}" for n in args.workers}}
    print(f"CPUs: {len(os.sched_getaffinity(0))}; {args.steps} timed steps after "
          f"{args.learning_starts}; {args.updates} updates a step; {args.rounds} rounds",
          flush=True)
    rates = {n: [] for n in cases}
    for r in range(args.rounds):
        for n in cases if r % 2 == 0 else cases[::-1]:  # drift cancels between rounds
            rates[n].append(rate(args.learning_starts, args.steps, n, args.updates))
        print(f"round {r + 1}: " + ", ".join(f"{name[n]} {rates[n][-1]:.1f}" for n in cases)
              + " steps/s", flush=True)
    print()
    print("| case | steps/s (median) | ratio to 1 env: median (min-max of rounds) |"
          f" ratio to {name[args.workers[0]]} |")
    print("|---|---|---|---|")
    base = args.workers[0]

    def ratio(n, m):
        values = [a / b for a, b in zip(rates[n], rates[m])]
        return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"

    for n in cases:
        print(f"| {name[n]} | {statistics.median(rates[n]):.1f} | {ratio(n, 0)} | "
              f"{ratio(n, base)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
