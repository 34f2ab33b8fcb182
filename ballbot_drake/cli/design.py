"""``ballbot design``: the LQR design (A, B, K, the closed-loop poles)."""

import json

from .common import add_config_option, config_from


def add_design_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "design", help="print the LQR design",
        description="Linearise the planar model (with and without the speed loop) with "
                    "Drake and print A, B, the LQR gain K and the closed-loop poles.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_config_option(p)
    p.set_defaults(func=run_design)


def run_design(args) -> int:
    import dataclasses

    import numpy as np

    from ..control import design_lqr

    design = design_lqr(config_from(args))
    poles = design.closed_loop_eigenvalues
    if args.json:
        out = {name: np.asarray(getattr(design, name)).tolist()
               for name in ("A_torque", "B_torque", "A", "B", "Q", "R", "K")}
        out["closed_loop_poles"] = [[p.real, p.imag] for p in poles]
        out["planar_params"] = dataclasses.asdict(design.params)
        out["virtual_wheel_speed_gain"] = design.k_v
        print(json.dumps(out))
        return 0
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    print("planar parameters:", design.params)
    print("paper's model (input: torque on phi)\nA_torque =\n", design.A_torque,
          "\nB_torque =", design.B_torque.ravel())
    print(f"design model (input: virtual-wheel target speed; speed-loop gain "
          f"{design.k_v:.3f} N m s/rad)\nA =\n", design.A, "\nB =", design.B.ravel())
    print("K =", design.K.ravel(), " (u = -K x, x = [theta, phi, theta', phi'])")
    print("closed-loop poles:", np.round(poles, 3))
    return 0
