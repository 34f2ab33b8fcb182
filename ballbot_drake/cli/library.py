"""``ballbot library``: the plans of the "library" controller.

    ballbot library build --out PATH   plan the library (the bound's trajectory
                                       optimisation, then the TVLQR along each plan)
    ballbot library info [PATH]        what a plan file holds (default: the shipped one)
"""

import json
import time
from pathlib import Path

from .common import add_config_option, config_from, number_arg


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
