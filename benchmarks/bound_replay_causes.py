"""Why the bound's plans fell in 3-D between the wheels: one cause at a time.

    python benchmarks/bound_replay_causes.py                 # 90 105 120 135 150
    python benchmarks/bound_replay_causes.py --alpha 120 --yaw-beta 17.5

For each direction it plans, as the bound did when the drives could add a
torque about the body's axis (``--yaw-torque-max``, 50 N m), a recovery from
``--yaw-beta`` (1 deg below that bound), and replays it in 3-D with LQR
tracking (``bound.replay``):

- as it is, and with one of the bound's relaxations idealised in the 3-D
  robot at a time: roller and floor friction 2.0 (static = dynamic), contacts
  ten times stiffer, rotor inertia ~0, the drives' speed loop five times
  stiffer, drives that keep the torque's direction (``common_scale``), the
  0.5 ms step; and with the plan's torque about the body's axis fed forward;
- open loop: the plan's motor torques without feedback
  (``bound.open_loop``), the body's tilt out of the plane after
  ``--open-loop-s`` (the plan has none);

and then the same for the bound without that torque (the default): its plan
from 1 deg below its bound (``--plain-beta``, by default found by
``beta_bound``) replayed as it is and at 0.5 ms, and its open-loop tilt out
of the plane.  Prints Markdown tables (docs/results.md, "The limit between
the wheels").
"""

import argparse
import math
import time
from dataclasses import replace

import numpy as np

# name -> (what it idealises, a function on the 3-D robot's Config)
VARIANTS = {
    "as planned": ("nothing", lambda c: None),
    "friction 2.0": ("static friction (roller, floor: static = dynamic = 2.0)",
                     lambda c: [setattr(c.contact, k, 2.0) for k in (
                         "roller_static_friction", "roller_dynamic_friction",
                         "floor_static_friction", "floor_dynamic_friction")]),
    "stiff contacts": ("rigid contacts (roller-ball and ball-floor 10x stiffer)",
                       lambda c: (setattr(c.contact, "point_contact_stiffness",
                                          10 * c.contact.point_contact_stiffness),
                                  setattr(c.contact, "ball_hydroelastic_modulus",
                                          10 * c.contact.ball_hydroelastic_modulus))),
    "no rotor inertia": ("massless drives (rotor inertia 1e-9)",
                         lambda c: setattr(c.motor, "rotor_inertia", 1e-9)),
    "stiff speed loop": ("torque commanded directly (speed gain x5)",
                         lambda c: setattr(c.motor, "speed_gain", 5 * c.motor.speed_gain)),
    "coordinated drives": ("the torque's direction kept under saturation",
                           lambda c: setattr(c.motor, "saturation", "common_scale")),
    "0.5 ms": ("the plant step", lambda c: setattr(c.contact, "time_step", 0.0005)),
}


def perpendicular_tilt_deg(episode, alpha_deg: float, t: float) -> float:
    """The body's tilt out of the plane of alpha at time t (degrees)."""
    tr = episode.trajectory
    i = min(int(np.searchsorted(tr.time, t)), len(tr.time) - 1)
    a = math.radians(alpha_deg)
    return math.degrees(-tr.tilt_x[i] * math.sin(a) + tr.tilt_y[i] * math.cos(a))


def outcome(episode) -> str:
    if episode.recovered:
        return "recovers"
    if episode.fell:
        return f"falls at {episode.fall_time_s:.2f} s"
    return f"not upright ({episode.final_tilt_deg:.1f} deg)"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, nargs="+", default=[90, 105, 120, 135, 150])
    parser.add_argument("--yaw-beta", type=float, nargs="+", default=None,
                        help="the tilts of the plans with the torque about the axis, one per "
                             "--alpha (default 17.0, 17.0, 17.5, 17.5, 17.0: 1 deg below "
                             "that bound)")
    parser.add_argument("--plain-beta", type=float, nargs="+", default=None,
                        help="the tilts of the plans without it, one per --alpha (default: "
                             "1 deg below beta_bound's figure, found here)")
    parser.add_argument("--yaw-torque-max", type=float, default=50.0)
    parser.add_argument("--open-loop-s", type=float, default=0.2)
    args = parser.parse_args()
    yaw_betas = args.yaw_beta or [{90: 17.0, 150: 17.0}.get(a, 17.5) for a in args.alpha]
    if len(yaw_betas) != len(args.alpha) or (args.plain_beta and
                                             len(args.plain_beta) != len(args.alpha)):
        parser.error("give one --yaw-beta and one --plain-beta per --alpha")

    from ballbot_drake import bound
    from ballbot_drake.params import Config

    base = Config()
    with_yaw = replace(bound.BoundSettings(), yaw_torque_max=args.yaw_torque_max)
    start = time.perf_counter()
    rows_yaw, rows_plain = [], []
    for k, alpha in enumerate(args.alpha):
        plan = bound.robust_check(base, alpha, yaw_betas[k], with_yaw)
        if not plan.feasible:
            rows_yaw.append(f"| {alpha:g} | {yaw_betas[k]:g} | no plan ({plan.status}) |")
            continue
        cells = []
        for _, change in VARIANTS.values():
            config = Config()
            change(config)
            cells.append(outcome(bound.replay(config, alpha, plan)))
        cells.append(outcome(bound.replay(base, alpha, plan, yaw=True)))
        ol = bound.open_loop(base, alpha, plan, args.open_loop_s)
        cells.append(f"{perpendicular_tilt_deg(ol, alpha, args.open_loop_s):.2f}")
        yaw_max = float(np.max(np.abs(plan.yaw_torque)))
        rows_yaw.append(f"| {alpha:g} | {yaw_betas[k]:g} | {yaw_max:.2f} | "
                        + " | ".join(cells) + " |")
        print(rows_yaw[-1], flush=True)

        if args.plain_beta:
            beta = args.plain_beta[k]
            found = None
        else:
            row = bound.beta_bound(base, alpha, replace(bound.BoundSettings(),
                                                        refine_knots=False), start_deg=10.0)
            found, beta = row["beta_bound_deg"], row["beta_bound_deg"] - 1.0
        plain = bound.robust_check(base, alpha, beta, bound.BoundSettings())
        if not plain.feasible:
            rows_plain.append(f"| {alpha:g} | {found} | {beta:g} | no plan ({plain.status}) |")
            continue
        step = Config()
        step.contact.time_step = 0.0005
        ol = bound.open_loop(base, alpha, plain, args.open_loop_s)
        rows_plain.append(
            f"| {alpha:g} | {found if found is not None else '-'} | {beta:g} | "
            f"{outcome(bound.replay(base, alpha, plain))} | "
            f"{outcome(bound.replay(step, alpha, plain))} | "
            f"{perpendicular_tilt_deg(ol, alpha, args.open_loop_s):.2f} |")
        print(rows_plain[-1], flush=True)

    names = list(VARIANTS) + ["axis torque fed forward",
                              f"open loop: tilt out of the plane at {args.open_loop_s:g} s (deg)"]
    print("\nPlans with a torque about the body's axis (up to "
          f"{args.yaw_torque_max:g} N m), replayed in 3-D:\n")
    print("| alpha | beta | axis torque max (N m) | " + " | ".join(names) + " |")
    print("|" + "---|" * (3 + len(names)))
    print("\n".join(rows_yaw))
    print("\nPlans without it (the bound now):\n")
    print("| alpha | bound (31 knots) | beta | replayed at 2 ms | at 0.5 ms | "
          f"open loop: tilt out of the plane at {args.open_loop_s:g} s (deg) |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows_plain))
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
