"""Wall time of recovery-map sweeps, 1 and 2 workers, and a 1,000-cell map.

    python benchmarks/map_speed.py [--skip-1000]

1. a 200-cell LQR map (alpha every 18 deg, beta 2..20 by 2, 5 s episodes)
   with 1 worker and with 2 workers, and the speed-up (target: >= 1.8x);
2. a 1,000-cell LQR map (alpha every 9 deg, beta 1..25 by 1, 5 s episodes)
   with 2 workers (target: <= 5 minutes on this 2-core machine).
Each sweep writes to a fresh temporary folder (nothing is resumed) and the
time includes starting the workers.
"""

import argparse
import tempfile
import time

from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.params import load_config


def timed_map(config, grid, workers):
    spec = make_spec(config, "lqr", grid, 5.0)
    with tempfile.TemporaryDirectory(prefix="map_speed_") as out:
        start = time.perf_counter()
        result = run_map(config, spec, out, workers=workers, progress=False)
        wall = time.perf_counter() - start
    return wall, result.summary()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-1000", action="store_true", help="skip the 1,000-cell map")
    args = parser.parse_args()
    config = load_config()
    grid = Grid(alpha_step=18.0, beta_max=20.0, beta_step=2.0)
    print(f"200-cell map ({len(grid.cells())} cells, 5 s episodes):")
    walls = {}
    for workers in (1, 2):
        walls[workers], summary = timed_map(config, grid, workers)
        print(f"  {workers} worker(s): {walls[workers]:7.1f} s  "
              f"({len(grid.cells()) / walls[workers]:.2f} cells/s, recovered "
              f"{summary['recovered_fraction']:.1%})", flush=True)
    print(f"  speed-up on 2 workers: {walls[1] / walls[2]:.2f}x (target >= 1.8x)")
    if not args.skip_1000:
        big = Grid(alpha_step=9.0, beta_max=25.0, beta_step=1.0)
        wall, summary = timed_map(config, big, 2)
        print(f"1,000-cell map ({len(big.cells())} cells, 5 s episodes, 2 workers): "
              f"{wall:.1f} s = {wall / 60:.2f} min (target <= 5 min); recovered "
              f"{summary['recovered_fraction']:.1%}")


if __name__ == "__main__":
    main()
