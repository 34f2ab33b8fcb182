"""Real-time factor of a 5 s LQR recovery in the full closed-loop diagram.

    python benchmarks/sim_speed.py [--repeats 3] [--alpha 210 --beta 7.5] [--alternatives]
        [--config FILE ...]

Prints, side by side in one run, for the default configuration and for the
old model (the project's earlier default: 5 ms "lagged", 5 rollers a row,
the 0.04 m ball mesh in Drake's pose) at 5 ms and at 1 ms, the real-time
factor of the bare diagram from ``build_diagram`` (what a user simulates)
and of ``EpisodeRunner`` (adds the fall monitor and the loggers used by maps
and plots), best and median of the repeats, on one core.  Run it as
``ballbot`` runs, with tcmalloc preloaded where installed
(``LD_PRELOAD=libtcmalloc_minimal.so.4 python benchmarks/sim_speed.py``),
or without to see the system's malloc; it prints which.  Target (issue):
6x real time at the default, moonshot 10x.

``--alternatives`` adds, in the same run, the default with one of its
fidelity choices undone at a time (through ``EpisodeRunner``): what each
costs, and what a faster default would give up (docs/time_step.md#speed).

``--config FILE [FILE ...]`` times each configuration through
``EpisodeRunner`` against the default in the same run, their repeats
interleaved (so a machine whose speed drifts slows both alike), and prints
each one's speed as a ratio to the default's (best against best, median
against median): e.g. ``--config examples/ball_icosphere.yaml``, or, were
the default to change, the earlier default kept as a file.
"""

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402

from ballbot_drake.diagram import build_diagram, plant_of  # noqa: E402
from ballbot_drake.estimator import inclination  # noqa: E402
from ballbot_drake.params import load_config  # noqa: E402
from ballbot_drake.recovery import (  # noqa: E402
    EpisodeRunner,
    apply_initial_tilt,
    settled_state,
)


def time_bare(config, alpha, beta, duration, repeats):
    diagram = build_diagram(config, "lqr")
    plant = plant_of(diagram)
    settled = settled_state(config)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    walls = []
    for _ in range(repeats):
        context.SetTime(0.0)
        diagram.SetDefaultContext(context)
        apply_initial_tilt(plant, plant.GetMyMutableContextFromRoot(context), settled,
                           alpha, beta)
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(duration)
        walls.append(time.perf_counter() - start)
    body = plant.GetBodyByName("body")
    beta_end = np.degrees(inclination(plant.EvalBodyPoseInWorld(
        plant.GetMyContextFromRoot(context), body).rotation().matrix()))
    return walls, beta_end


def time_runner(config, alpha, beta, duration, repeats):
    runner = EpisodeRunner(config, "lqr")
    walls = []
    for _ in range(repeats):
        result = runner.run(alpha, beta, duration)
        walls.append(result.wall_s)
    return walls, result.final_tilt_deg


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--alpha", type=float, default=210.0)
    parser.add_argument("--beta", type=float, default=7.5)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--alternatives", action="store_true",
                        help="also time the default with one fidelity choice undone at a time")
    parser.add_argument("--config", nargs="+", metavar="FILE",
                        help="time these configurations against the default, interleaved, "
                        "and print the ratios (skips the default table)")
    args = parser.parse_args()
    if args.repeats < 1 or args.duration <= 0:
        parser.error("--repeats must be at least 1 and --duration positive")
    print(f"LQR recovery from alpha {args.alpha:g} deg, beta {args.beta:g} deg, "
          f"{args.duration:g} s simulated, {args.repeats} repeats, one core")
    print(f"{'time step':>10} {'what':>14} {'RTF best':>9} {'RTF median':>11} "
          f"{'ms/step':>8} {'final beta':>11}")
    from ballbot_drake.allocator import loaded

    print(f"malloc: {loaded()}")
    if args.config:
        compare_configs(args.config, args.alpha, args.beta, args.duration, args.repeats)
        return
    for name, step in (("default", None), ("old model", 0.005), ("old model", 0.001)):
        config = load_config()
        if name == "old model":
            c = config.contact
            c.time_step, c.discrete_contact_approximation = step, "lagged"
            c.ball_resolution_hint, c.ball_mesh_diagonal_up = 0.04, False
            config.robot.rollers_per_row = 5
        h = config.contact.time_step
        print(name)
        for what, fn in (("build_diagram", time_bare), ("EpisodeRunner", time_runner)):
            walls, final = fn(config, args.alpha, args.beta, args.duration, args.repeats)
            print(_row(h, what, walls, final, args.duration))

    if args.alternatives:
        print("the default with one choice undone (EpisodeRunner); what it gives up")
        for what, change, loses in ALTERNATIVES:
            config = load_config()
            change(config)
            walls, final = time_runner(config, args.alpha, args.beta, args.duration,
                                       args.repeats)
            print(_row(config.contact.time_step, what, walls, final, args.duration)
                  + f"  ({loses})")


def compare_configs(paths, alpha, beta, duration, repeats):
    """The default and each config through EpisodeRunner, one episode of
    each in turn per repeat; then each config's speed against the
    default's."""
    configs = [("default", load_config())] + [(p, load_config(p)) for p in paths]
    runners = [(name, EpisodeRunner(config, "lqr"), config) for name, config in configs]
    walls = {name: [] for name, _, _ in runners}
    cpus = {name: [] for name, _, _ in runners}
    finals = {}
    for _ in range(repeats):
        for name, runner, _ in runners:
            start = time.process_time()
            result = runner.run(alpha, beta, duration)
            cpus[name].append(time.process_time() - start)
            walls[name].append(result.wall_s)
            finals[name] = result.final_tilt_deg
    base, base_cpu = walls["default"], cpus["default"]
    print("(then: the process's CPU time, best, which a busy machine disturbs less than "
          "the wall clock)")
    for name, _, config in runners:
        w, cpu = walls[name], cpus[name]
        ratio = ("" if name == "default" else
                 f"  {min(base) / min(w):.2f}x the default best, "
                 f"{statistics.median(base) / statistics.median(w):.2f}x median, "
                 f"{min(base_cpu) / min(cpu):.2f}x in CPU time")
        print(_row(config.contact.time_step, "EpisodeRunner", w, finals[name], duration)
              + f"  cpu {min(cpu) / (duration / config.contact.time_step) * 1e3:.3f} ms/step"
              + f"  {name}{ratio}")


def _row(h, what, walls, final, duration):
    """One line of the table: real-time factors (best, median), ms a plant
    step (best), the final inclination."""
    best, median = min(walls), statistics.median(walls)
    return (f"{h * 1000:>8g}ms {what:>14} {duration / best:>9.1f} {duration / median:>11.1f} "
            f"{best / (duration / h) * 1e3:>8.3f} {final:>10.2f}d")


def _set(section, **values):
    def change(config):
        for key, value in values.items():
            setattr(getattr(config, section), key, value)
    return change


# (label, change to the default, what the change gives up: docs/time_step.md)
ALTERNATIVES = (
    ("mesh 0.04 m", _set("contact", ball_resolution_hint=0.04),
     "three-fold symmetry between the wheels: edges 11 / 13 deg"),
    ("point contact", _set("contact", ball_floor_contact="point"),
     "hydroelastic ball-floor contact; edges 1 deg lower"),
    ("5 ms step", _set("contact", time_step=0.005),
     "the edge to 0.5 deg in 3 of 5 directions; twice the error in the motion"),
    ("icosphere mesh", _set("contact", ball_mesh="icosphere", ball_icosphere_frequency=14),
     "off the grid: at alpha 105, beta 11 deg the LQR recovers at 2 ms, falls at 0.5 ms"),
)


if __name__ == "__main__":
    main()
