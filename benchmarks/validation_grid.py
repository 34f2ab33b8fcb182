"""Rank policies on the validation grid, disjoint from the report grid.

    python benchmarks/validation_grid.py POLICY.pt [POLICY.pt ...] [--config FILE]
        [--workers N]

Maps the LQR and each policy (compound) on alpha = 7.5 + 15 k degrees
(24 directions, between the report grid's), beta = 10.5 to 15.5 by 1
(144 cells, around the recovery edge), 5 s episodes, and prints the
recovered cells of each.  The shipped policy is the best of the candidate
runs here (docs/results.md), chosen without looking at the report grid.
"""

import argparse
import multiprocessing as mp
import os
import sys
from pathlib import Path

ALPHAS = [7.5 + 15.0 * k for k in range(24)]
BETAS = [10.5 + k for k in range(6)]

_RUNNER = {}


def _init(config_path, controller, policy):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from ballbot_drake.params import load_config
    from ballbot_drake.recovery import EpisodeRunner

    _RUNNER["r"] = EpisodeRunner(load_config(config_path), controller, policy, log=False)


def _run(cell):
    return cell, _RUNNER["r"].run(*cell, 5.0).recovered


def recovered_cells(config_path, controller, policy, workers):
    cells = [(a, b) for a in ALPHAS for b in BETAS]
    with mp.get_context("spawn").Pool(workers, _init, (config_path, controller, policy)) as pool:
        return sum(ok for _, ok in pool.imap_unordered(_run, cells))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="*", type=Path, help="policy files to rank")
    parser.add_argument("--config", help="a parameter YAML (default: the defaults)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--no-lqr", action="store_true", help="skip the LQR's map")
    args = parser.parse_args()
    for path in args.policies:
        if not path.is_file():
            parser.error(f"no policy file {path}")
    n = len(ALPHAS) * len(BETAS)
    if not args.no_lqr:
        print(f"lqr: {recovered_cells(args.config, 'lqr', None, args.workers)}/{n}", flush=True)
    for path in args.policies:
        got = recovered_cells(args.config, "compound", str(path), args.workers)
        print(f"{path}: {got}/{n}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
