"""``ballbot library``: the plans of the "library" controller.

    ballbot library build --out PATH   plan the library (the bound's trajectory
                                       optimisation, then the TVLQR along each plan)
    ballbot library info [PATH]        what a plan file holds (default: the shipped one)
    ballbot library clone --out DIR    the library's recoveries cloned into a residual
                                       policy (behaviour cloning; training/demonstrations.py)
"""

import json
import time
from pathlib import Path

from .common import UserError, add_config_option, config_from, number_arg


def add_library_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "library", help="the plans of the library controller (build, info)",
        description="The library controller (--controller library) tracks optimal recoveries "
                    "(the bound's trajectory optimisation from rest) with a time-varying LQR, "
                    "choosing the plan from the estimated state. 'build' plans a library into "
                    "a file; 'info' says what a file holds.")
    sub = p.add_subparsers(dest="library_command", metavar="ACTION", required=True)
    b = sub.add_parser("build", help="plan a library into --out (minutes: one solve a tilt)",
                       description="Plans from rest at tilts beta-start, beta-start + "
                                   "beta-step, ... (until one fails; the top then half a "
                                   "step lower) toward each --alpha (directions of the "
                                   "distinct sector: the symmetry unfolds them), with the "
                                   "drives' current limit times --current-margin, and the "
                                   "TVLQR along each; prints the time it takes.")
    b.add_argument("--out", type=Path, required=True, help="the .npz file to write")
    b.add_argument("--alpha", type=number_arg("alpha"), nargs="+",
                   default=[90.0, 105.0, 120.0, 135.0, 150.0],
                   help="directions, degrees, in the distinct sector (default: %(default)s)")
    b.add_argument("--beta-start", type=number_arg("beta start", True), default=6.0,
                   help="the first tilt, degrees (default: %(default)s)")
    b.add_argument("--beta-step", type=number_arg("beta step", True), default=1.0,
                   help="degrees between tilts (default: %(default)s)")
    b.add_argument("--beta-max", type=number_arg("beta max", True), default=20.0,
                   help="the largest tilt tried, degrees (default: %(default)s)")
    b.add_argument("--current-margin", type=number_arg("current margin", True), default=0.9,
                   help="the plans' current limit as a fraction of motor.current_limit, so "
                        "that the feedback has authority left (default: %(default)s)")
    add_config_option(b)
    b.set_defaults(func=run_library_build)
    i = sub.add_parser("info", help="what a plan file holds",
                       description="The metadata and the plans of a plan file (one JSON "
                                   "object); a missing or corrupt file exits 2.")
    i.add_argument("path", type=Path, nargs="?", default=None,
                   help="the plan file (default: the shipped one)")
    add_config_option(i)
    i.set_defaults(func=run_library_info)
    c = sub.add_parser(
        "clone", help="clone the library's recoveries into a residual policy (minutes)",
        description="Runs the library controller from --episodes random tilts in the gym "
                    "environment and fits an actor to its command as a residual on the LQR "
                    "with the ball's position free (controller.residual_base: lqr_free, "
                    "which the --config must set: examples/residual_on_free_lqr.yaml). "
                    "Writes DIR/policy.pt (a policy for --controller compound with that "
                    "--config, or train.init_policy), policy.json, demonstrations.npz and "
                    "clone.png (the fit's losses).")
    c.add_argument("--out", type=Path, required=True, help="the folder to write")
    c.add_argument("--episodes", type=int, default=200,
                   help="recoveries demonstrated (default: %(default)s)")
    c.add_argument("--beta-min", type=number_arg("beta min", True), default=6.0,
                   help="the smallest initial tilt, degrees (default: %(default)s)")
    c.add_argument("--beta-max", type=number_arg("beta max", True), default=18.0,
                   help="the largest initial tilt, degrees (default: %(default)s)")
    c.add_argument("--noise", type=number_arg("noise"), default=0.1,
                   help="Gaussian noise added to the executed action (the label stays the "
                        "library's), in action units (default: %(default)s)")
    c.add_argument("--epochs", type=int, default=150,
                   help="passes of the fit over the data (default: %(default)s)")
    c.add_argument("--seed", type=int, default=0, help="tilts, noise and fit (default: 0)")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_option(c)
    c.set_defaults(func=run_library_clone)


def run_library_build(args) -> int:
    from ..plan_library import LibrarySpec, build_and_save, top_tilts

    config = config_from(args)
    spec = LibrarySpec(alphas_deg=list(args.alpha), beta_start_deg=args.beta_start,
                       beta_step_deg=args.beta_step, beta_max_deg=args.beta_max,
                       current_margin=args.current_margin)
    start = time.perf_counter()
    lib = build_and_save(config, args.out, spec, progress=lambda line: print(line, flush=True))
    print(f"{len(lib.plans)} plans, top tilts {top_tilts(lib)}, in "
          f"{time.perf_counter() - start:.0f} s -> {args.out}")
    return 0


def run_library_info(args) -> int:
    from ..controllers.library import load_library

    config = config_from(args)
    lib = load_library(args.path, config)
    plans = [{"alpha_deg": p.alpha_deg, "beta_deg": p.beta_deg,
              "duration_s": round(p.duration, 3)} for p in lib.plans]
    print(json.dumps({"meta": lib.meta, "plans": plans}))
    return 0


def run_library_clone(args) -> int:
    from ..training.demonstrations import clone_to_folder

    if args.episodes < 2:
        raise UserError(f"--episodes must be at least 2 (one held out), got {args.episodes}")
    if args.epochs < 1:
        raise UserError(f"--epochs must be at least 1, got {args.epochs}")
    if not args.beta_min < args.beta_max <= 60:
        raise UserError(f"need --beta-min < --beta-max <= 60, got {args.beta_min}, "
                         f"{args.beta_max}")
    config = config_from(args)
    if config.controller.residual_base != "lqr_free":
        raise UserError("the clone is a residual on the LQR with the ball's position free: "
                        "give a --config with controller.residual_base: lqr_free (e.g. "
                        "examples/residual_on_free_lqr.yaml)")
    summary = clone_to_folder(config, args.out, args.episodes, (args.beta_min, args.beta_max),
                              args.noise, args.epochs, args.seed,
                              progress=not args.no_progress,
                              config_path=None if args.config is None else str(args.config))
    print(json.dumps(summary))
    return 0
