"""Is the plant step converged at the recovery edge?  Maps at several steps.

    python benchmarks/edge_convergence.py [--steps S ...] [--compound [--policy P]] [--mpc]
        [--config FILE] [--alpha-step 30 --beta-max 18 --beta-step 2] [--symmetry]
        [--workers N] [--out DIR]

Maps the LQR (with --compound also the shipped compound policy, with --mpc
the constrained MPC) on one
grid at each plant step (default: the configuration's step and a reference
4 times finer) and prints, for each, the recovered cells, the area and the
recovery edge by direction, then every step against the finest: the cells
whose outcome differs and why the finer step's episode fell there, and
whether the coarsest step is within 2 cells of the reference for each
controller (the project's criterion, docs/time_step.md).  --symmetry runs
one direction of each orbit of the robot's symmetry and counts its cells
for all (maps.MapSpec.symmetry; 5 of 24 directions at --alpha-step 15).
With --out the
maps are kept (and a killed run resumes from them); without, they go to a
temporary folder.
"""

import argparse
import collections
import dataclasses
import tempfile
from pathlib import Path

from ballbot_drake.maps import Grid, make_spec, run_map
from ballbot_drake.params import load_config
from ballbot_drake.paths import DEFAULT_POLICY


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=float, nargs="+",
                        help="plant time steps in seconds (default: the config's and 4x finer)")
    parser.add_argument("--config", help="a parameter YAML (default: the defaults)")
    parser.add_argument("--compound", action="store_true",
                        help="also map the shipped compound policy")
    parser.add_argument("--policy", type=Path, default=DEFAULT_POLICY,
                        help="the compound controller's policy (default: the shipped one)")
    parser.add_argument("--mpc", action="store_true", help="also map the constrained MPC")
    parser.add_argument("--no-lqr", action="store_true", help="skip the LQR")
    parser.add_argument("--alpha-step", type=float, default=30.0)
    parser.add_argument("--beta-max", type=float, default=18.0)
    parser.add_argument("--beta-step", type=float, default=2.0)
    parser.add_argument("--symmetry", action="store_true",
                        help="fold each map by the robot's symmetry (see above)")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel workers (default: one a core)")
    parser.add_argument("--out", type=Path, help="keep the maps here (default: a temporary folder)")
    args = parser.parse_args()
    base = load_config(args.config)
    if args.steps is None:
        args.steps = [base.contact.time_step, base.contact.time_step / 4]
    if any(not (0 < s <= 0.02) for s in args.steps):
        parser.error("each step must lie in (0, 0.02] seconds")
    grid = Grid(args.alpha_step, args.beta_max, args.beta_step)
    controllers = ([] if args.no_lqr else ["lqr"]) + (["compound"] if args.compound else []) \
        + (["mpc"] if args.mpc else [])
    steps = sorted(set(args.steps), reverse=True)

    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp)
        maps = {}
        for step in steps:
            config = dataclasses.replace(
                base, contact=dataclasses.replace(base.contact, time_step=step))
            for name in controllers:
                policy = args.policy if name == "compound" else None
                spec = make_spec(config, name, grid, config.episode.duration, policy,
                                 symmetry=args.symmetry)
                print(f"{name} at {step * 1e3:g} ms: {len(grid.cells())} cells", flush=True)
                folder = f"{name}_{step * 1e3:g}ms" + ("_symmetry" if args.symmetry else "")
                maps[name, step] = run_map(config, spec, root / folder,
                                           workers=args.workers, progress=False)

    finest = steps[-1]
    print(f"\n{len(grid.cells())} cells (alpha every {grid.alpha_step:g} deg, beta "
          f"{grid.beta_step:g}-{grid.beta_max:g} deg by {grid.beta_step:g}), 5 s episodes")
    for name in controllers:
        for step in steps:
            s = maps[name, step].summary()
            edges = ", ".join(f"{a}: {e:g}" for a, e in s["recovery_edge_by_alpha"].items())
            print(f"  {name:<8} {step * 1e3:>5g} ms: {s['recovered_cells']:>4} recovered, "
                  f"area {s['recovered_area_deg2']:6.0f} deg^2; edge by alpha: {edges}")
        fine = {(c.alpha_deg, c.beta_deg): c for c in maps[name, finest].cells}
        for step in steps[:-1]:
            differ = [c for c in maps[name, step].cells
                      if c.recovered != fine[c.alpha_deg, c.beta_deg].recovered]
            only_coarse = [c for c in differ if c.recovered]
            reasons = collections.Counter(fine[c.alpha_deg, c.beta_deg].fall_reason
                                          for c in only_coarse)
            print(f"  {name:<8} {step * 1e3:>5g} ms against {finest * 1e3:g} ms: {len(differ)} "
                  f"cells differ ({len(only_coarse)} recovered only at {step * 1e3:g} ms; "
                  f"how those fall at {finest * 1e3:g} ms: {dict(reasons)})")
            if step == steps[0] and len(steps) > 1:
                verdict = "within" if len(differ) <= 2 else "NOT within"
                print(f"  {name:<8} {step * 1e3:g} ms is {verdict} 2 cells of the reference")


if __name__ == "__main__":
    main()
