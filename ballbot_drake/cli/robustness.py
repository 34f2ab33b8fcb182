"""``ballbot robustness``: the controllers against a robot that differs
from their model (``ballbot_drake.robustness``)."""

import json
from pathlib import Path

from .common import (
    UserError,
    add_backend_options,
    add_config_option,
    add_controller_option,
    backend_from,
    config_from,
    controller_policy,
)


def add_robustness_parser(subparsers) -> None:
    from ..robustness import DIRECTIONS, EDGE_BETAS, PERTURBATIONS

    names = ", ".join(f"{n} ({p.unit}: {' '.join(f'{v:g}' for v in p.values)})"
                      for n, p in PERTURBATIONS.items())
    p = subparsers.add_parser(
        "robustness", help="recovered share under one perturbation of the robot at a time",
        description="Perturb the simulated robot one parameter at a time while the "
                    "controller keeps its nominal model, and count the trials it passes: "
                    f"tilts of {'/'.join(f'{b:g}' for b in EDGE_BETAS)} deg toward "
                    f"{'/'.join(f'{a:g}' for a in DIRECTIONS)} deg (the robot's distinct "
                    "directions), or for push a push at rest toward each. Perturbations "
                    f"and their default values: {names}. Writes robustness.json, "
                    "robustness.csv and robustness.png into --out (with the rows of other "
                    "controllers already there); resumes an interrupted run.")
    add_controller_option(p)
    p.add_argument("--policy", type=Path,
                   help="policy for --controller compound (default: the shipped one)")
    p.add_argument("--label", help="the controller's name in the rows and the figure "
                                   "(default: --controller; e.g. compound_dr for another policy)")
    p.add_argument("--perturbation", nargs="+", metavar="NAME",
                   help="perturbations to run (default: all)")
    p.add_argument("--values", nargs="+", type=float, metavar="V",
                   help="values for a single --perturbation (default: its range)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    add_backend_options(p)
    add_config_option(p)
    p.set_defaults(func=run_robustness)


def run_robustness(args) -> int:
    from ..plots import plot_robustness
    from ..robustness import (
        PERTURBATIONS,
        load_rows,
        merge_rows,
        perturbed,
        run_perturbation,
        summary_score,
    )

    config = config_from(args)
    names = args.perturbation or list(PERTURBATIONS)
    for name in names:
        if name not in PERTURBATIONS:
            raise UserError(f"unknown perturbation {name!r}: choose one of "
                            f"{', '.join(PERTURBATIONS)}")
    if args.values is not None and len(names) != 1:
        raise UserError("--values needs exactly one --perturbation")
    policy = controller_policy(args.controller, args.policy)
    plan = {n: (args.values if args.values is not None else PERTURBATIONS[n].values)
            for n in names}
    for name, values in plan.items():  # every value checked before anything runs
        for v in values:
            perturbed(config, name, v)
    backend = backend_from(args)
    backend["progress"] = backend["progress"] and not args.json
    rows = []
    for name, values in plan.items():
        rows += run_perturbation(config, args.controller, policy, name, values, args.out,
                                 label=args.label, **backend)
    args.out.mkdir(parents=True, exist_ok=True)
    everything = merge_rows(load_rows(args.out), rows)
    score = summary_score(everything)
    (args.out / "robustness.json").write_text(
        json.dumps({"rows": everything, "score": score}, indent=2) + "\n")
    lines = ["controller,perturbation,value,unit,trials,recovered,recovered_fraction"]
    lines += [f"{r['controller']},{r['perturbation']},{r['value']:g},{r['unit']},{r['trials']},"
              f"{r['recovered']},{r['recovered_fraction']:.3f}" for r in everything]
    (args.out / "robustness.csv").write_text("\n".join(lines) + "\n")
    plot_robustness(everything, args.out / "robustness.png")
    if args.json:
        print(json.dumps(rows))
        return 0
    for r in rows:
        print(f"{r['controller']:<9} {r['perturbation']:<16} {r['value']:>7g} {r['unit']:<12} "
              f"{r['recovered']:>3}/{r['trials']:<3} {r['recovered_fraction']:6.0%}")
    label = args.label or args.controller
    print(f"score ({label}, mean recovered fraction): {score['overall'][label]:.2f}")
    print(f"wrote {args.out}/robustness.json, robustness.csv, robustness.png")
    return 0
