"""``ballbot recovery-map`` (the initial tilts one controller recovers from)
and ``ballbot compare`` (the LQR and the compound controller on one grid).

The maps themselves are ``maps.run_map`` and ``maps.compare_maps``; this
module reads the options and prints the summaries.
"""

import json
from pathlib import Path

from .. import controllers
from .common import (
    add_backend_options,
    add_config_option,
    add_controller_option,
    add_grid_options,
    add_symmetry_option,
    backend_from,
    config_from,
    controller_policy,
    duration_from,
    grid_from,
    policy_path_from,
    print_map_summary,
)


def add_maps_parsers(subparsers) -> None:
    """recovery-map, then compare."""
    p = subparsers.add_parser(
        "recovery-map", help="map the initial tilts a controller recovers from",
        description="Run one episode per initial tilt (alpha over [0, 360) by alpha-step, "
                    "beta over (0, beta-max] by beta-step) and write cells.csv, cells.json, "
                    "summary.json and recovery_map.png (the paper's polar figure) into "
                    "--out. An interrupted map resumes from --out/cells.jsonl.")
    add_controller_option(p, what="the controller to map")
    p.add_argument("--policy", type=Path,
                   help="policy file for --controller compound (default: the shipped "
                        "training/policies/compound_ddpg.pt)")
    add_grid_options(p)
    add_symmetry_option(p)
    add_backend_options(p)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_config_option(p)
    p.set_defaults(func=run_recovery_map)

    p = subparsers.add_parser(
        "compare", help="map LQR and compound (and others) on the same grid, side by side",
        description="Map the LQR and the compound controller on the same grid (into "
                    "--out/lqr and --out/compound), draw both maps and the cells only one of "
                    "them recovers (comparison.png), and print the area ratio. With --mpc, "
                    "also the MPC (--out/mpc, comparison_mpc.png: MPC against LQR); with --also "
                    "library, the library controller the same way.")
    p.add_argument("--policy", type=Path,
                   help="policy file (default: the shipped training/policies/compound_ddpg.pt)")
    add_grid_options(p)
    add_symmetry_option(p)
    add_backend_options(p)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--mpc", action="store_true",
                   help="map the constrained MPC too (--controller mpc)")
    others = [n for n in controllers.names(cli=True)
              if n not in ("lqr", "compound", "mpc") and not controllers.get(n).takes_policy]
    p.add_argument("--also", nargs="+", choices=others, default=[], metavar="NAME",
                   help="more controllers to map beside them, each into --out/NAME and "
                        "drawn against the LQR in comparison_NAME.png "
                        f"(choices: {', '.join(others)}; e.g. --also library)")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
    add_config_option(p)
    p.set_defaults(func=run_compare)


def run_recovery_map(args) -> int:
    from ..maps import make_spec, run_map

    config = config_from(args)
    policy = controller_policy(args.controller, args.policy)
    spec = make_spec(config, args.controller, grid_from(args), duration_from(args, config),
                     policy, symmetry=args.symmetry)
    result = run_map(config, spec, args.out, **backend_from(args))
    summary = result.summary()
    if args.json:
        print(json.dumps(summary))
    else:
        print_map_summary(summary)
        print(f"wrote {args.out}/recovery_map.png, cells.csv, cells.json, summary.json")
    return 0


def run_compare(args) -> int:
    from ..maps import compare_maps
    from ..plots import plot_comparison

    config = config_from(args)
    maps, out = compare_maps(config, grid_from(args), duration_from(args, config),
                             policy_path_from(args.policy), args.out, mpc=args.mpc,
                             symmetry=args.symmetry, others=tuple(dict.fromkeys(args.also)),
                             **backend_from(args))
    figures = ["comparison.png"]
    plot_comparison(maps["lqr"], maps["compound"], args.out / "comparison.png")
    for name in (["mpc"] if args.mpc else []) + list(dict.fromkeys(args.also)):
        plot_comparison(maps["lqr"], maps[name], args.out / f"comparison_{name}.png")
        figures.append(f"comparison_{name}.png")
    (args.out / "comparison.json").write_text(json.dumps(out, indent=2) + "\n")
    if args.json:
        print(json.dumps(out))
    else:
        for name in ("lqr", "compound"):
            print_map_summary(out[name])
        if args.mpc:
            print_map_summary(out["mpc"]["summary"])
        print(f"area ratio compound/LQR: {_ratio(out['area_ratio'])}; cells only the "
              f"compound recovers: {out['only_compound']}, only the LQR: {out['only_lqr']}")
        if args.mpc:
            m = out["mpc"]
            print(f"area ratio MPC/LQR: {_ratio(m['area_ratio'])}; cells only the MPC "
                  f"recovers: {m['only_mpc']}, only the LQR: {m['only_lqr']}")
        for name in dict.fromkeys(args.also):
            m = out[name]
            print_map_summary(m["summary"])
            print(f"area ratio {name}/LQR: {_ratio(m['area_ratio'])}; cells only the "
                  f"{name} controller recovers: {m[f'only_{name}']}, only the LQR: "
                  f"{m['only_lqr']}")
        print(f"wrote {args.out}/" + ", ".join(figures))
    return 0


def _ratio(value) -> str:
    return "n/a (the LQR recovers nothing)" if value is None else f"{value:.2f}"
