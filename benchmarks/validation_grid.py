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


def recovered_cells(config_path, controller, policy, workers):
    """Recovered cells of the validation grid, on the map sweeps' workers."""
    from ballbot_drake.params import dump_config, load_config
    from ballbot_drake.sweep import _init_worker, _run_cell

    cells = [(a, b, 5.0) for a in ALPHAS for b in BETAS]
    init = (dump_config(load_config(config_path)), controller, policy)
    with mp.get_context("spawn").Pool(workers, _init_worker, init) as pool:
        return sum(row["outcome"] == "recovered" for row in pool.imap_unordered(_run_cell, cells))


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
