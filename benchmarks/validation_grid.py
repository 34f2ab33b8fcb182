"""Rank policies on the validation grid, disjoint from the report grid.

    python benchmarks/validation_grid.py POLICY.pt [POLICY.pt ...] [--config FILE]
        [--workers N] [--mirror-lines]

Maps the LQR and each policy (compound) on alpha = 7.5 + 15 k degrees
(24 directions, between the report grid's), beta = 10.5 to 15.5 by 1
(144 cells, around the recovery edge), 5 s episodes, and prints the
recovered cells of each.  With --mirror-lines, also the six directions on
the wheels' mirror lines (toward each wheel and away from it: 30, 90, ...,
330 deg for the default wheels, those of --config's wheels otherwise) at the
same half-degree betas (36 cells, none on the report grid), where the
canonical wedge's edges lie.  The shipped policy is the best of
the candidate runs here (docs/results.md), chosen without looking at the
report grid.
"""

import argparse
import os
import sys
from pathlib import Path

ALPHAS = [7.5 + 15.0 * k for k in range(24)]
BETAS = [10.5 + k for k in range(6)]


def recovered_cells(config_path, controller, policy, workers, alphas=ALPHAS):
    """Recovered cells of the validation grid, run as the maps run their cells."""
    from ballbot_drake.cells import run_cells
    from ballbot_drake.maps import episode_task
    from ballbot_drake.params import load_config

    cells = [(a, b, 5.0) for a in alphas for b in BETAS]
    recovered = []
    run_cells(episode_task(load_config(config_path), controller, policy), cells,
              lambda row: recovered.append(row["outcome"] == "recovered"), workers=workers)
    return sum(recovered)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="*", type=Path, help="policy files to rank")
    parser.add_argument("--config", help="a parameter YAML (default: the defaults)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--no-lqr", action="store_true", help="skip the LQR's map")
    parser.add_argument("--mirror-lines", action="store_true",
                        help="also the six mirror-line directions (36 cells)")
    args = parser.parse_args()
    if args.workers < 1:
        parser.error(f"--workers must be at least 1, got {args.workers}")
    for path in args.policies:
        if not path.is_file():
            parser.error(f"no policy file {path}")
    grids = [("", ALPHAS)]
    if args.mirror_lines:
        from ballbot_drake.params import ConfigError, load_config
        from ballbot_drake.symmetry import (
            mirror_line_directions_deg,
            three_wheels_120_apart,
        )

        try:
            wheels = load_config(args.config).robot.wheel_azimuths_deg
        except (ConfigError, OSError) as err:
            parser.error(str(err))
        if not three_wheels_120_apart(wheels):
            parser.error(f"--mirror-lines needs three wheels 120 deg apart, got {wheels}")
        grids.append((" (mirror lines)", mirror_line_directions_deg(wheels)))
    runs = ([] if args.no_lqr else [("lqr", "lqr", None)]) + \
        [(str(path), "compound", str(path)) for path in args.policies]
    for name, controller, policy in runs:
        for label, alphas in grids:
            got = recovered_cells(args.config, controller, policy, args.workers, alphas)
            print(f"{name}{label}: {got}/{len(alphas) * len(BETAS)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
