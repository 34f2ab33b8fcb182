"""The MPC's solve times, failures and speed in the full diagram.

    python benchmarks/mpc_solve_times.py [--config FILE] [--alpha-step 30]
        [--betas 6 9 11 12 13]

Runs the MPC (--controller mpc) from each tilt (alpha every --alpha-step,
the betas given: inside, at and beyond the edge), 5 s episodes on one core,
and prints the distribution of the per-period solve times (all periods, and
those where a limit was active and OSQP was called), the share of periods
whose horizon QP was infeasible, and the real-time factor beside the LQR's
from the same tilts.
"""

import argparse
import time

import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="a parameter YAML (default: the defaults)")
    parser.add_argument("--alpha-step", type=float, default=30.0)
    parser.add_argument("--betas", type=float, nargs="+", default=[6.0, 9.0, 11.0, 12.0, 13.0])
    args = parser.parse_args()

    from ballbot_drake.params import load_config
    from ballbot_drake.recovery import EpisodeRunner

    config = load_config(args.config)
    tilts = [(a, b) for a in np.arange(0.0, 360.0, args.alpha_step) for b in args.betas]
    runners = {name: EpisodeRunner(config, name, log=False) for name in ("lqr", "mpc")}
    problem = runners["mpc"].handles.mpc_system.problem
    times, qp_times, failures, periods = [], [], 0, 0
    sim = {"lqr": 0.0, "mpc": 0.0}
    wall = {"lqr": 0.0, "mpc": 0.0}
    recovered = {"lqr": 0, "mpc": 0}
    for alpha, beta in tilts:
        for name, runner in runners.items():
            start = time.perf_counter()
            result = runner.run(float(alpha), float(beta), 5.0)
            wall[name] += time.perf_counter() - start
            sim[name] += result.sim_time_s
            recovered[name] += result.recovered
            if name == "mpc":
                t = np.asarray(problem.solve_times) * 1e3
                times.extend(t)
                # Periods where a limit was active: the solver was called.
                qp_times.extend(t[np.asarray(problem.called, dtype=bool)])
                failures += problem.failures
                periods += len(t)
    t, q = np.asarray(times), np.asarray(qp_times)
    print(f"{len(tilts)} tilts, {periods} MPC periods; recovered: LQR {recovered['lqr']}, "
          f"MPC {recovered['mpc']}")
    print(f"solve time per period (ms): median {np.median(t):.2f}, "
          f"95th {np.percentile(t, 95):.2f}, "
          f"99th {np.percentile(t, 99):.2f}, max {t.max():.2f}")
    if q.size:
        print(f"  periods with a limit active ({q.size}, {q.size / periods:.0%}): median "
              f"{np.median(q):.2f}, 95th {np.percentile(q, 95):.2f}, max {q.max():.2f}")
    print(f"horizon QP infeasible (knot-0 limits used): {failures} of {periods} periods "
          f"({failures / periods:.1%})")
    for name in ("lqr", "mpc"):
        print(f"{name}: {sim[name]:.0f} s simulated in {wall[name]:.0f} s: "
              f"{sim[name] / wall[name]:.1f}x real time")


if __name__ == "__main__":
    main()
