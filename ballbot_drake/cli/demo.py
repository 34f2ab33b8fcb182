"""``ballbot demo``: the main job, the paper's evaluation in one folder.

1. the LQR, the position-free LQR (lqr_free: about the anchor nearest the
   ball), the shipped compound policy, the constrained MPC and the library
   controller (the bound's plans tracked by TVLQR) on a coarse recovery-area
   map, with the comparison figures (comparison.png: LQR and compound;
   comparison_lqr_free.png, comparison_mpc.png, comparison_library.png: LQR
   and each of the others); by default one direction of
   each orbit of the robot's symmetry is run and the rest are its images
   (--no-symmetry runs every direction: all 12 of the default 30-deg grid);
2. a tilt where the LQR falls and the compound controller recovers, picked
   from the maps (the paper's example is alpha 210, beta 7.5), and for it
   the paper's figures 7 and 9 (tilt and motor speeds over the first 1.25 s,
   both controllers) and an HTML replay of each;
3. a summary table of the five controllers on stdout (and summary.json).
"""

import argparse
import json
import time
from pathlib import Path

from .common import (
    add_backend_options,
    add_config_option,
    add_grid_options,
    add_symmetry_option,
    backend_from,
    config_from,
    duration_from,
    grid_from,
    policy_path_from,
    print_map_summary,
)

CONTROLLERS = ("lqr", "lqr_free", "compound", "mpc", "library")  # the table's order

# The help text: the docstring above, less its first line (none under python -OO).
DESCRIPTION = __doc__.split("\n", 1)[1].strip() if __doc__ else None


def add_demo_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "demo", help="the main job: maps, comparison, time figures, replays",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", type=Path,
                   help="policy file (default: the shipped training/policies/compound_ddpg.pt)")
    add_grid_options(p, alpha_step=30.0, beta_max=21.0, beta_step=1.5)
    add_symmetry_option(p, default=True)
    add_backend_options(p)
    p.add_argument("--out", type=Path, default=Path("demo_out"),
                   help="output folder (default: demo_out)")
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    add_config_option(p)
    p.set_defaults(func=run_demo)


def representatives(config, grid) -> list[float]:
    from ..maps import orbit_representatives

    return sorted(set(orbit_representatives(grid, config.robot.wheel_azimuths_deg).values()))


def run_demo(args) -> int:
    from ..allocator import loaded
    from ..maps import compare_maps, pick_case
    from ..plots import plot_comparison, plot_recovery, plot_time_figures
    from ..policy import load_policy
    from ..recovery import replay_html

    start = time.perf_counter()
    config = config_from(args)
    policy_path = policy_path_from(args.policy)
    policy = load_policy(policy_path)  # a bad file stops here, before any output
    grid = grid_from(args)
    duration = duration_from(args, config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"ballbot demo: {len(grid.cells())} tilts x {len(CONTROLLERS)} controllers, "
          f"{duration:g} s each; policy {policy_path}", flush=True)
    if args.symmetry:
        print(f"  run at alpha {', '.join(f'{a:g}' for a in representatives(config, grid))} "
              "deg; the other directions are their images under the robot's symmetry "
              "(--no-symmetry: run them all)", flush=True)
    maps, comparison = compare_maps(config, grid, duration, policy_path, out,
                                    folder=lambda name: f"map_{name}", mpc=True,
                                    symmetry=args.symmetry, others=("lqr_free", "library"),
                                    **backend_from(args))
    plot_comparison(maps["lqr"], maps["compound"], out / "comparison.png")
    plot_comparison(maps["lqr"], maps["lqr_free"], out / "comparison_lqr_free.png")
    plot_comparison(maps["lqr"], maps["mpc"], out / "comparison_mpc.png")
    plot_comparison(maps["lqr"], maps["library"], out / "comparison_library.png")

    (alpha, beta), why = pick_case(comparison)
    print(f"time figures at alpha {alpha:g}, beta {beta:g} deg: {why}", flush=True)
    episodes = {}
    for name, pol in (("lqr", None), ("compound", policy), ("mpc", None)):
        result, html = replay_html(config, name, alpha, beta, duration, pol)
        (out / f"replay_{name}.html").write_text(html)
        plot_recovery(result, out / f"recovery_{name}.png")
        episodes[name] = result
    plot_time_figures([episodes["lqr"], episodes["compound"]], out / "time_figures.png",
                      horizon=1.25)

    summary = {
        "maps": {name: m.summary() for name, m in maps.items()},
        "area_ratio": comparison["area_ratio"],
        "only_compound": comparison["only_compound"],
        "only_lqr": comparison["only_lqr"],
        "mpc_area_ratio": comparison["mpc"]["area_ratio"],
        "lqr_free_area_ratio": comparison["lqr_free"]["area_ratio"],
        "library_area_ratio": comparison["library"]["area_ratio"],
        "case": {"alpha_deg": alpha, "beta_deg": beta, "why": why,
                 "episodes": {n: e.summary() for n, e in episodes.items()}},
        "wall_s": round(time.perf_counter() - start, 1),
        "malloc": loaded(),  # the ballbot command preloads tcmalloc where installed
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary))
        return 0
    print()
    print(f"{'controller':<10} {'recovered':>10} {'fraction':>9} {'area deg^2':>11} "
          f"{'case outcome':>24}")
    for name in CONTROLLERS:
        s = maps[name].summary()
        e = episodes.get(name)
        outcome = "-" if e is None else "recovered" if e.recovered else (
            f"fell ({e.fall_reason})" if e.fell else "not settled")
        print(f"{name:<10} {s['recovered_cells']:>6}/{s['cells']:<3} "
              f"{s['recovered_fraction']:>9.1%} {s['recovered_area_deg2']:>11.0f} "
              f"{outcome:>24}")
    ratio = comparison["area_ratio"]
    mpc_ratio = comparison["mpc"]["area_ratio"]
    if ratio is None:
        print("area ratios: the LQR recovers nothing")
    else:
        print(f"area ratio compound/LQR: {ratio:.2f}; lqr_free/LQR: "
              f"{comparison['lqr_free']['area_ratio']:.2f}; MPC/LQR: {mpc_ratio:.2f}; "
              f"library/LQR: {comparison['library']['area_ratio']:.2f}")
    for name in CONTROLLERS:
        print_map_summary(maps[name].summary())
    print(f"\nwrote {out}/: comparison.png, comparison_{{lqr_free,mpc,library}}.png, "
          f"time_figures.png, recovery_{{lqr,compound,mpc}}.png, "
          f"replay_{{lqr,compound,mpc}}.html, map_{{{','.join(CONTROLLERS)}}}/, "
          f"summary.json  ({summary['wall_s']:.0f} s, malloc: "
          f"{summary['malloc']})")
    return 0
