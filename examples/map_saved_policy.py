"""Map the recovery area of a saved policy (the compound controller) and of the LQR.

    python examples/map_saved_policy.py --policy training/policies/compound_ddpg.pt \
        --out runs/map --alpha-step 30 --beta-max 20 --beta-step 2

Uses the maps API directly; the CLI equivalent is `ballbot compare`.
"""

import argparse
from pathlib import Path

from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.params import load_config
from ballbot_drake.paths import DEFAULT_POLICY
from ballbot_drake.plots import plot_comparison


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", type=Path, default=DEFAULT_POLICY)
    parser.add_argument("--out", type=Path, default=Path("runs/map"))
    parser.add_argument("--alpha-step", type=float, default=30.0)
    parser.add_argument("--beta-max", type=float, default=20.0)
    parser.add_argument("--beta-step", type=float, default=2.0)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)

    config = load_config()
    grid = Grid(args.alpha_step, args.beta_max, args.beta_step)
    maps = {}
    for controller, policy in (("lqr", None), ("compound", args.policy)):
        spec = make_spec(config, controller, grid, args.duration, policy)
        maps[controller] = run_map(config, spec, args.out / controller, workers=args.workers)
        s = maps[controller].summary()
        print(f"{controller}: recovered {s['recovered_fraction']:.1%} of {s['cells']} cells, "
              f"{s['recovered_area_deg2']:.0f} deg^2")
    plot_comparison(maps["lqr"], maps["compound"], args.out / "comparison.png")
    print(f"wrote {args.out / 'comparison.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
