"""Which design makes the paper's triangle?  LQR maps over design changes.

    python benchmarks/design_maps.py [--out DIR] [--workers N]
        [--alpha-step 30 --beta-max 21 --beta-step 1.5]
        [--controller compound [--policy P]] [--designs NAME ...] [--symmetry]

Maps the LQR (robot and model changed together: these are designs, not
model errors) for a few changes of the default design, one at a time, and
prints for each the recovered area and the edges toward the wheels
(alpha 90, 210, 330), away from them (30, 150, 270) and between: the paper's
triangle is an edge toward the wheels below the edge away from them
("triangle" = mean away - mean toward, in degrees).  Draws every map in one
figure, DIR/design_maps.png.  ``--controller compound`` maps the shipped
policy instead (trained on the default design: on another one its residual
is a policy applied off its training design, its LQR the design's own).
``--symmetry`` folds each map by the robot's symmetry (maps.MapSpec.symmetry),
except the 35-degree zenith's: there the robot barely balances and rounding
has split the images of a tilt (docs/time_step.md).
"""

import argparse
import copy
from pathlib import Path

import numpy as np

DESIGNS = {
    "default": {},
    "zenith 35": {"robot.wheel_zenith_deg": 35.0},
    "zenith 55": {"robot.wheel_zenith_deg": 55.0},
    "COM x0.8": {"robot.com_height": 0.339 * 0.8},
    "COM x1.2": {"robot.com_height": 0.339 * 1.2},
    "current x0.75": {"motor.current_limit": 3.0},
    "current x1.5": {"motor.current_limit": 6.0},
    "rollers mu 0.6": {"contact.roller_static_friction": 0.6,
                       "contact.roller_dynamic_friction": 0.55,
                       "contact.floor_static_friction": 0.9,
                       "contact.floor_dynamic_friction": 0.8},
    "floor mu 0.4": {"contact.floor_static_friction": 0.4,
                     "contact.floor_dynamic_friction": 0.35},
}
TOWARD, AWAY = (90.0, 210.0, 330.0), (30.0, 150.0, 270.0)
NOT_FOLDED = {"zenith 35"}  # mapped in full even with --symmetry (see above)


def design_config(base, changes):
    from ballbot_drake.params import validate

    config = copy.deepcopy(base)
    for dotted, value in changes.items():
        section, name = dotted.split(".")
        setattr(getattr(config, section), name, value)
    return validate(config)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("design_maps"))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--alpha-step", type=float, default=30.0)
    parser.add_argument("--beta-max", type=float, default=21.0)
    parser.add_argument("--beta-step", type=float, default=1.5)
    parser.add_argument("--controller", choices=("lqr", "compound"), default="lqr")
    parser.add_argument("--policy", type=Path, default=None,
                        help="with --controller compound (default: the shipped policy)")
    parser.add_argument("--designs", nargs="+", choices=list(DESIGNS), default=list(DESIGNS),
                        metavar="NAME", help=f"some of: {', '.join(DESIGNS)}")
    parser.add_argument("--symmetry", action="store_true",
                        help="fold the maps by the robot's symmetry (not zenith 35's)")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ballbot_drake.maps import Grid, make_spec, run_map
    from ballbot_drake.params import load_config
    from ballbot_drake.plots import _marker_size, _polar_axes, _scatter_map

    base = load_config()
    grid = Grid(args.alpha_step, args.beta_max, args.beta_step)
    results = {}
    policy = None
    if args.controller == "compound":
        from ballbot_drake.paths import DEFAULT_POLICY

        policy = args.policy or DEFAULT_POLICY
    label = {"lqr": "LQR", "compound": "compound"}[args.controller]
    for name in args.designs:
        config = design_config(base, DESIGNS[name])
        fold = args.symmetry and name not in NOT_FOLDED
        spec = make_spec(config, args.controller, grid, config.episode.duration, policy,
                         symmetry=fold)
        folder = args.out / (name.replace(" ", "_").replace(".", "p") + ("_symmetry" if fold
                                                                          else ""))
        results[name] = run_map(config, spec, folder, workers=args.workers, progress=False)
        s = results[name].summary()
        edge = {float(a): e for a, e in s["recovery_edge_by_alpha"].items()}
        toward = np.mean([edge.get(a, 0.0) for a in TOWARD])
        away = np.mean([edge.get(a, 0.0) for a in AWAY])
        print(f"{name:<15} {s['recovered_cells']:>4}/{s['cells']} cells, area "
              f"{s['recovered_area_deg2']:5.0f} deg^2; edge toward the wheels {toward:5.2f}, away "
              f"{away:5.2f}, triangle {away - toward:+5.2f} deg", flush=True)
    n = len(results)
    cols = 3
    fig = plt.figure(figsize=(4.6 * cols, 4.8 * int(np.ceil(n / cols))))
    beta_max = grid.beta_max + grid.beta_step / 2
    for k, (name, result) in enumerate(results.items()):
        ax = fig.add_subplot(int(np.ceil(n / cols)), cols, k + 1, projection="polar")
        _polar_axes(ax, beta_max)
        _scatter_map(ax, grid, result.recovered_grid(), beta_max, _marker_size(grid) * 0.6)
        ax.set_title(f"{label}, {name}: {result.summary()['recovered_area_deg2']:.0f} deg$^2$",
                     fontsize=9)
    fig.tight_layout()
    path = args.out / "design_maps.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
