"""Sample efficiency against the limit: a study's actors on a validation grid
that reaches the bound, against environment steps.

    python benchmarks/sample_efficiency.py STUDY [STUDY ...] [--every K]
        [--workers N] [--out sample_efficiency.png]

STUDY is a ``ballbot study`` folder (or any folder of run folders) whose runs
kept their evaluated actors (``--set train.keep_evaluated_actors=true``:
``RUN/actors/step_NNNNNN.pt``).  Each K-th actor of each run (and its last)
is mapped as the compound controller on the limit's validation grid: alpha
= 7.5 + 15 k deg (24 directions, between the report grid's), beta = 10.5 to
18.5 by 1 (216 cells: from the LQR's edge up to the bound's), 5 s episodes.
The grid's directions form four orbits of six under the robot's symmetry, so
one direction of each is run (36 cells) and counts for its orbit, as
``--symmetry`` maps do (refused for a controller that is not symmetric).
The LQR, the position-free LQR (lqr_free), the MPC and the library controller
are mapped on the same grid and drawn as lines, with the bound: the cells at
or below it, the bound at a direction between two of the report grid's taken
as the lower of theirs (``docs/figures/bound_refined.json``; an estimate: the
bound was not solved there). Results are kept in STUDY/sample_efficiency.json,
so a second call maps only the new actors. The maps run on the default
configuration (or ``--config``'s), each actor on the residual base its policy
file records (``controller.residual_base``); actors trained on another env
config in other ways need that config given.
"""

import argparse
import hashlib
import json
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ALPHAS = [7.5 + 15.0 * k for k in range(24)]
BETAS = [10.5 + k for k in range(9)]
BOUND_ROWS = ROOT / "docs" / "figures" / "bound_refined.json"
CACHE = "sample_efficiency.json"
REFERENCES = ("lqr", "lqr_free", "mpc", "library")


def representatives(config) -> dict[float, int]:
    """One direction of each orbit of ALPHAS, with the orbit's size
    (``maps.orbit_representatives``, as the maps fold theirs)."""
    from collections import Counter
    from types import SimpleNamespace

    from ballbot_drake.maps import orbit_representatives

    grid = SimpleNamespace(alphas=ALPHAS, alpha_step=15.0)  # the directions it reads
    return dict(Counter(orbit_representatives(grid, config.robot.wheel_azimuths_deg).values()))


def recovered(config, controller, policy, reps, workers, betas) -> int:
    """Recovered cells of the whole grid (each run cell counted for its orbit)."""
    from ballbot_drake import controllers
    from ballbot_drake.cells import run_cells
    from ballbot_drake.maps import episode_task, symmetry_refusal

    reason = symmetry_refusal(config, controllers.make(controller))
    if reason:
        raise SystemExit(f"{controller}: cannot fold the grid by the symmetry: {reason}")
    rows = []
    run_cells(episode_task(config, controller, None if policy is None else str(policy)),
              [(a, b, 5.0) for a in reps for b in betas], rows.append,
              workers=min(workers, len(reps) * len(betas)))
    return sum(reps[r["alpha_deg"]] for r in rows if r["outcome"] == "recovered")


def on_its_base(config, policy_path):
    """``config`` with the residual base the policy file records (a run on
    ``controller.residual_base: lqr_free`` is mapped on that base)."""
    import copy

    from ballbot_drake.policy_file import load_policy

    base = load_policy(policy_path).residual_base
    if base == config.controller.residual_base:
        return config
    config = copy.deepcopy(config)
    config.controller.residual_base = base
    return config


def bound_cells(betas) -> int:
    rows = {r["alpha_deg"]: r["beta_bound_deg"] for r in json.loads(BOUND_ROWS.read_text())}
    count = 0
    for a in ALPHAS:
        lower, upper = (a - 7.5) % 360.0, (a + 7.5) % 360.0
        bound = min(rows[lower], rows[upper])
        count += sum(b <= bound + 1e-9 for b in betas)
    return count


def actors(run_dir: Path, every: int) -> list[tuple[int, Path]]:
    found = sorted((int(p.stem.split("_")[1]), p) for p in (run_dir / "actors").glob("step_*.pt"))
    picked = found[::every]
    if found and found[-1] not in picked:
        picked.append(found[-1])
    return picked


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("studies", nargs="+", type=Path, help="study folders")
    parser.add_argument("--every", type=int, default=1,
                        help="map every K-th kept actor of each run (and its last; default 1)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=Path("sample_efficiency.png"))
    parser.add_argument("--config", type=Path, default=None,
                        help="the parameter YAML the actors were trained with (default: the "
                             "defaults)")
    parser.add_argument("--betas", type=float, nargs="+", default=BETAS,
                        help="the grid's inclinations, deg (default: 10.5 to 18.5 by 1); "
                             "the cache is kept per grid")
    args = parser.parse_args()
    if args.every < 1 or args.workers < 1:
        parser.error("--every and --workers must be at least 1")
    from ballbot_drake.params import load_config

    config = load_config(args.config)
    reps = representatives(config)
    betas = sorted(args.betas)
    grid_key = ",".join(f"{b:g}" for b in betas)
    config_key = "default" if args.config is None else Path(args.config).name
    cache_path = args.studies[0] / CACHE
    cache = json.loads(cache_path.read_text()) if cache_path.is_file() else {}

    def remember(key, compute):
        key = f"{grid_key}|{config_key}|{key}"
        if key not in cache:
            cache[key] = compute()
            cache_path.write_text(json.dumps(cache, indent=1) + "\n")
        return cache[key]

    lines = {name: remember(f"reference:{name}",
                            lambda name=name: recovered(config, name, None, reps, args.workers,
                                                        betas))
             for name in REFERENCES}
    lines["bound (estimate)"] = bound_cells(betas)
    curves = {}
    for study in args.studies:
        for run_dir in sorted(p for p in study.iterdir() if (p / "actors").is_dir()):
            points = []
            for step, path in actors(run_dir, args.every):
                key = f"actor:{run_dir.name}:{step}:{sha(path)}"
                n = remember(key, lambda path=path: recovered(on_its_base(config, path),
                                                              "compound", path, reps,
                                                              args.workers, betas))
                points.append((step, n))
                print(f"{run_dir.name} step {step}: {n} of {len(ALPHAS) * len(betas)}",
                      flush=True)
            curves[f"{study.name}/{run_dir.name}"] = points
    for name, n in lines.items():
        print(f"{name}: {n} of {len(ALPHAS) * len(betas)}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 5))
    for name, points in curves.items():
        if len(points) == 1:  # one policy, not a run: a marker
            ax.plot(*zip(*points), marker="*", ms=12, ls="none", label=name)
        elif points:
            ax.plot(*zip(*points), marker=".", label=name)
    styles = {"lqr": ("tab:gray", ":"), "lqr_free": ("tab:olive", "-."),
              "mpc": ("tab:brown", (0, (3, 1, 1, 1))), "library": ("tab:cyan", "--"),
              "bound (estimate)": ("black", "-")}
    for name, n in lines.items():
        color, ls = styles[name]
        ax.axhline(n, color=color, ls=ls, lw=1.3, label=f"{name} ({n})")
    ax.set_ylim(0, len(ALPHAS) * len(betas) * 1.02)
    ax.set_xlim(left=-5000)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"recovered cells of {len(ALPHAS) * len(betas)} (validation grid, "
                  f"β {betas[0]:g}-{betas[-1]:g}°)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
