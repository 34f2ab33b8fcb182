"""LQR, compound and MPC against the physical limit: the table of docs/results.md.

    ballbot compare --mpc --alpha-step 15 --beta-max 20 --beta-step 1 --out cmp/
    ballbot recovery-map --controller library --alpha-step 15 --beta-max 20 --beta-step 1 \
        --symmetry --out cmp/library
    ballbot bound --alpha-step 15 --replay --out bound/ --maps cmp/lqr cmp/compound cmp/mpc
    python benchmarks/controllers_vs_bound.py cmp/ bound/ [--figure bound.png]
    python benchmarks/controllers_vs_bound.py cmp/ docs/figures/bound_directions.json

The bound is a `ballbot bound --out` folder (its bound.json) or a JSON file
of the same rows (docs/figures/bound_directions.json: every direction of the
report grid solved for itself).  ``--figure`` draws the bound's curve over
each map (``plots.plot_bound``).

Prints, as Markdown: each controller's recovered area and its share of the
bound's area on the same grid (the cells at or below the bound in each
direction), and the edge by direction (the largest beta below which every
tilt is recovered) for the five directions the robot's symmetry makes
distinct, beside the bound and its 3-D replay.
"""

import argparse
import json
from pathlib import Path

import numpy as np


def edge(result, alpha):
    """Largest beta with every beta' <= beta recovered at this alpha."""
    grid = result.grid
    i = grid.alphas.index(alpha)
    rec = result.recovered_grid()[i]
    last = 0.0
    for j, beta in enumerate(grid.betas):
        if not rec[j]:
            break
        last = beta
    return last


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", type=Path, help="ballbot compare --mpc --out folder")
    parser.add_argument("bound", type=Path,
                        help="ballbot bound --alpha-step --out folder, or a JSON file of its rows")
    parser.add_argument("--figure", type=Path, default=None,
                        help="draw the bound over each map into this PNG")
    parser.add_argument("--only", nargs="+", default=None, metavar="NAME",
                        help="the maps to draw in --figure (default: all)")
    args = parser.parse_args()

    from ballbot_drake.maps import cell_areas, load_map

    # The compare folder's maps, and any other map folder in it (such as a
    # `ballbot recovery-map --controller library --out cmp/library`).
    names = ["lqr", "compound", "mpc"] + sorted(
        p.name for p in args.maps.iterdir()
        if p.name not in ("lqr", "compound", "mpc") and (p / "cells.json").is_file())
    maps = {name: load_map(args.maps / name) for name in names
            if (args.maps / name / "cells.json").is_file()}
    bound_file = args.bound / "bound.json" if args.bound.is_dir() else args.bound
    bound_rows = sorted(json.loads(bound_file.read_text()), key=lambda r: r["alpha_deg"])
    rows = {r["alpha_deg"]: r for r in bound_rows}
    grid = next(iter(maps.values())).grid
    missing = [a for a in grid.alphas if a not in rows]
    if missing:
        raise SystemExit(f"the bound lacks directions {missing}: run it with the maps' "
                         f"alpha step ({grid.alpha_step:g})")
    areas = cell_areas(grid)
    under = np.array([[b <= rows[a]["beta_bound_deg"] + 1e-9 for b in grid.betas]
                      for a in grid.alphas])
    bound_area = float((areas * under).sum())
    print("| controller | recovered cells | area (deg²) | share of the bound's area |")
    print("|---|---|---|---|")
    for name, m in maps.items():
        s = m.summary()
        print(f"| {name} | {s['recovered_cells']}/{s['cells']} | {s['recovered_area_deg2']:.0f} "
              f"| {s['recovered_area_deg2'] / bound_area:.0%} |")
    print(f"| bound | {int(under.sum())}/{under.size} | {bound_area:.0f} | 100% |")
    print()
    names = list(maps)
    print("| α (°) | " + " | ".join(f"{n} edge" for n in names)
          + " | bound | largest tilt whose plan recovers in 3-D |")
    print("|---|" + "---|" * len(names) + "---|---|")
    for alpha in (90.0, 105.0, 120.0, 135.0, 150.0):
        r = rows[alpha]
        if r.get("replay_edge_deg") is not None:  # ballbot bound --replay: the replay edge
            rep = f"{r['replay_edge_deg']:g}"
        else:
            rep = {True: f"{r.get('replay_beta_deg', '?')}: recovers",
                   False: f"falls ({r.get('replay_fall_reason')})",
                   None: r.get("replay_note", "-")}[r.get("replay_recovered")]
        print(f"| {alpha:g} | " + " | ".join(f"{edge(maps[n], alpha):g}" for n in names)
              + f" | {r['beta_bound_deg']:g} | {rep} |")
    if args.figure is not None:
        from ballbot_drake.plots import plot_bound

        drawn = [maps[n] for n in (args.only or names) if n in maps]
        print(f"wrote {plot_bound(bound_rows, drawn, args.figure)}")


if __name__ == "__main__":
    main()
