"""``ballbot bound``: the largest tilt from which the robot can physically
recover, by trajectory optimisation (``ballbot_drake.bound``)."""

import json
from pathlib import Path

from .common import UserError, add_config_option, config_from, number_arg


def add_bound_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "bound", help="the physical limit of recovery (trajectory optimisation)",
        description="For a direction alpha, the largest initial tilt beta (a scan by 2 deg, "
                    "refined by --tolerance) from which a torque history was found that "
                    "takes the robot from beta at rest to upright at rest under the drives' "
                    "limits and the wheels' and floor's traction (normal forces >= 0, "
                    "friction cones). DirectCollocation on the planar "
                    "model in the plane of alpha, solved by SNOPT or IPOPT. With --alpha: one "
                    "direction; with --alpha-step: all directions (the robot's three-fold and "
                    "mirror symmetry fills in the rest), written to --out with bound.json, "
                    "bound.csv and bound.png (the bound over the maps of --maps).")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--alpha", type=number_arg("alpha"),
                       help="one direction, degrees from world +x about +z")
    which.add_argument("--alpha-step", type=number_arg("alpha step", positive=True),
                       help="every direction 0, S, 2S, ... < 360 (needs --out)")
    p.add_argument("--out", type=Path,
                   help="folder for bound.json (with --alpha: its one row), and with "
                        "--alpha-step bound.csv and bound.png")
    p.add_argument("--maps", type=Path, nargs="*", default=[], metavar="DIR",
                   help="recovery-map folders (ballbot recovery-map / compare --out/NAME) "
                        "to draw under the bound")
    p.add_argument("--solver", choices=("snopt", "ipopt"), default="snopt",
                   help="nonlinear solver from the Drake wheel (default: %(default)s)")
    p.add_argument("--knots", type=int, default=31,
                   help="collocation knots (default: %(default)s)")
    p.add_argument("--tolerance", type=number_arg("tolerance", positive=True), default=0.25,
                   help="the refinement's step, degrees (default: %(default)s)")
    p.add_argument("--beta-max", type=number_arg("beta max", positive=True), default=30.0,
                   help="the largest tilt tried, degrees (default: %(default)s)")
    p.add_argument("--beta-start", type=number_arg("beta start", positive=True), default=2.0,
                   help="the scan's first tilt, degrees (default: %(default)s); a failure "
                        "below the bound is retried from the plans above it and reported")
    p.add_argument("--no-knot-refinement", action="store_true",
                   help="keep --knots (by default the refinement is repeated with 2 k - 1 "
                        "knots, up to 61, until the figure stops moving)")
    p.add_argument("--single-start", action="store_true",
                   help="one start and one solver per tilt (by default each tilt is tried "
                        "from the last plan found and the LQR's motion, with SNOPT and IPOPT)")
    p.add_argument("--yaw-torque-max", type=number_arg("yaw torque max"), default=0.0,
                   help="N m: let the drives add a torque about the body's axis (default "
                        "%(default)s: such a torque turns the body out of the plane in 3-D, "
                        "docs/results.md; a figure with it is not a bound)")
    p.add_argument("--replay", action="store_true",
                   help="also replay the optimised trajectory from 1 deg below the bound in "
                        "the 3-D simulation (feed-forward with LQR tracking) and say whether "
                        "it recovers")
    p.add_argument("--replay-yaw", action="store_true",
                   help="with --replay: feed forward the plan's torque about the body's axis "
                        "as well (the bound may share the traction among the wheels with it; "
                        "without, the drives hold the ball from spinning about that axis)")
    p.add_argument("--every-direction", action="store_true",
                   help="with --alpha-step: solve every direction, not one of each set "
                        "that the robot's symmetry makes equal (to show that they agree)")
    p.add_argument("--json", action="store_true",
                   help="print one line of JSON (with --alpha) or the rows (--alpha-step)")
    add_config_option(p)
    p.set_defaults(func=run_bound)


def _settings(args):
    from ..bound import BoundSettings

    if not 5 <= args.knots <= 400:
        raise UserError(f"--knots must lie in [5, 400], got {args.knots}")
    if not 2.0 < args.beta_max <= 60.0:
        raise UserError(f"--beta-max must lie in (2, 60] degrees, got {args.beta_max:g}")
    if args.yaw_torque_max < 0:
        raise UserError(f"--yaw-torque-max must be >= 0, got {args.yaw_torque_max:g}")
    if args.beta_start >= args.beta_max:
        raise UserError(f"--beta-start ({args.beta_start:g}) must lie below --beta-max "
                        f"({args.beta_max:g})")
    return BoundSettings(knots=args.knots, solver=args.solver, tolerance_deg=args.tolerance,
                         yaw_torque_max=args.yaw_torque_max,
                         multistart=not args.single_start,
                         refine_knots=not args.no_knot_refinement)


def run_bound(args) -> int:
    from ..bound import beta_bound, bound_directions, replay_check

    if args.replay_yaw and not args.replay:
        raise UserError("--replay-yaw goes with --replay")
    config = config_from(args)
    settings = _settings(args)
    if args.alpha is not None:
        if args.maps:
            raise UserError("--maps draws the bound of every direction: use it with "
                            "--alpha-step")
        row = beta_bound(config, args.alpha, settings, high_deg=args.beta_max,
                         start_deg=args.beta_start)
        if args.replay:
            row |= replay_check(config, row, settings, yaw=args.replay_yaw)
        row.pop("trajectory")
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / "bound.json").write_text(json.dumps(row, indent=2) + "\n")
        if args.json:
            print(json.dumps(row))
        else:
            print(f"alpha {row['alpha_deg']:g} deg: the robot can recover from at most "
                  f"{row['beta_bound_deg']:.2f} deg ({row['solver']}: infeasible from "
                  f"{row['beta_infeasible_deg']:.2f}; {row['checks']} solves, "
                  f"{row['wall_s']:.0f} s)")
            if args.replay:
                print(_replay_text(row))
            if args.out is not None:
                print(f"wrote {args.out}/bound.json")
        return 0
    if args.out is None:
        raise UserError("--alpha-step needs --out")
    if 360.0 % args.alpha_step > 1e-9:
        raise UserError(f"--alpha-step must divide 360, got {args.alpha_step:g}")
    from ..maps import load_map
    from ..plots import plot_bound

    maps = []
    for folder in args.maps:
        if not (folder / "cells.json").is_file():
            raise UserError(f"not a recovery-map folder (no cells.json): {folder}")
        maps.append(load_map(folder))
    rows = bound_directions(config, args.alpha_step, settings, high_deg=args.beta_max,
                            start_deg=args.beta_start, fold=not args.every_direction,
                            progress=not args.json, check_replay=args.replay,
                            replay_yaw=args.replay_yaw)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bound.json").write_text(json.dumps(rows, indent=2) + "\n")
    lines = ["alpha_deg,beta_bound_deg,beta_infeasible_deg,solved_at_alpha_deg"]
    lines += [f"{r['alpha_deg']:g},{r['beta_bound_deg']:.3f},{r['beta_infeasible_deg']:.3f},"
              f"{r['solved_at_alpha_deg']:g}" for r in rows]
    (args.out / "bound.csv").write_text("\n".join(lines) + "\n")
    plot_bound(rows, maps, args.out / "bound.png")
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(f"alpha {r['alpha_deg']:6.1f}: bound {r['beta_bound_deg']:6.2f} deg"
                  + (f"; {_replay_text(r)}" if args.replay else ""))
        print(f"wrote {args.out}/bound.json, bound.csv, bound.png")
    return 0



def _replay_text(row: dict) -> str:
    outcome = {True: "recovers", False: f"falls ({row.get('replay_fall_reason')})",
               None: row.get("replay_note", "not replayed")}[row["replay_recovered"]]
    yaw = " and its yaw torque" if row.get("replay_yaw") else ""
    edge = row.get("replay_edge_deg")
    edge_text = ("" if "replay_edge_deg" not in row else
                 f"; the largest tilt whose plan recovers in 3-D: {edge:.2f} deg" if edge
                 is not None else "; no plan within 3 deg of the bound recovers in 3-D")
    return (f"the trajectory from {row['replay_beta_deg']:.2f} deg, replayed in 3-D with LQR "
            f"tracking{yaw}: {outcome}{edge_text}")
