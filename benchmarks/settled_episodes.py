"""Episodes that stop when their outcome is known: the same outcomes, faster.

    python benchmarks/settled_episodes.py [--alpha-step 15 --beta-max 20 --beta-step 1]
        [--controllers lqr compound] [--workers 2] [--symmetry]

Maps each controller on the grid twice in one run, with full-length
episodes (``episode.settled_tilt_deg`` 0) and with the default stop in the
LQR's region of attraction (ballbot_drake/settled.py), and prints for each:
the cells whose outcome differs (the goal: none), the wall time of each and
their ratio.  The default grid is the report grid (480 cells, about an hour
on two cores for both controllers, about a quarter of it with
``--symmetry``, which runs 5 of the 24 directions); ``--alpha-step 60 --beta-max 16
--beta-step 2`` takes a few minutes.
"""

import argparse
import copy
import tempfile
import time
from pathlib import Path

from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.params import load_config
from ballbot_drake.paths import DEFAULT_POLICY


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--alpha-step", type=float, default=15.0)
    parser.add_argument("--beta-max", type=float, default=20.0)
    parser.add_argument("--beta-step", type=float, default=1.0)
    parser.add_argument("--controllers", nargs="+", default=["lqr", "compound"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None,
                        help="keep the maps in OUT/CONTROLLER/{full,stopped} (default: a "
                             "temporary folder); a map already there resumes, and then its "
                             "wall time counts only the cells run now")
    parser.add_argument("--symmetry", action="store_true",
                        help="fold each map by the robot's symmetry (run one direction of "
                             "each orbit, as `ballbot recovery-map --symmetry`)")
    args = parser.parse_args(argv)
    grid = Grid(args.alpha_step, args.beta_max, args.beta_step)
    stopped = load_config(args.config)
    full = copy.deepcopy(stopped)
    full.episode.settled_tilt_deg = 0.0
    print(f"grid: {len(grid.cells())} cells; stop region: inclination up to "
          f"{stopped.episode.settled_tilt_deg:g} deg; {args.workers} workers")
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out if args.out is not None else Path(tmp)
        for name in args.controllers:
            policy = DEFAULT_POLICY if name == "compound" else None
            walls, outcomes = {}, {}
            for label, config in (("full", full), ("stopped", stopped)):
                spec = make_spec(config, name, grid, config.episode.duration, policy,
                                 symmetry=args.symmetry)
                start = time.perf_counter()
                result = run_map(config, spec, root / name / label, workers=args.workers,
                                 progress=False)
                walls[label] = time.perf_counter() - start
                outcomes[label] = {(c.alpha_deg, c.beta_deg): c.outcome for c in result.cells}
            differ = sorted(c for c in outcomes["full"]
                            if outcomes["full"][c] != outcomes["stopped"][c])
            recovered = sum(o == "recovered" for o in outcomes["full"].values())
            print(f"{name}: {recovered} of {len(grid.cells())} recovered; cells that differ: "
                  f"{len(differ)} {differ[:10]}; wall full {walls['full']:.0f} s, stopped "
                  f"{walls['stopped']:.0f} s: {walls['full'] / walls['stopped']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
