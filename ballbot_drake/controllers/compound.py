""""compound": the LQR plus a learned residual on the virtual-wheel target
speeds, sagittal and coronal (the paper's compound controller); with
``controller.residual_base: library`` the residual is added to the library
controller's command instead (``library.py``), with ``lqr_free`` to the LQR
with the ball's position free (``lqr.position_free_gain``: it holds the ball
where it is; the base of the library's demonstrations,
``training/demonstrations.py``).

The residual comes from ``policy`` (a policy file or a loaded
``policy.Policy``, run by ``policy.PolicySystem``) or, without one, from the
exported input "residual" (the gym adapter's action, in rad/s), held for one
``controller.residual_period`` like the policy's output so that gym and
diagram rollouts match; either fades out near upright below
``controller.residual_gate_deg`` (``control.residual_gate``).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.primitives import Adder, MatrixGain

from ..control import GatedResidualHold
from .base import Controller, ControllerPorts, register
from .lqr import add_lqr


@register
@dataclass
class Compound(Controller):
    """``policy``: a path or a loaded Policy; None exports "residual"."""

    name = "compound"
    label = "compound"
    summary = "LQR plus the learned residual (--policy)"
    takes_policy = True
    needs_policy = True
    policy: object = None

    def settled_stop(self, config) -> bool:
        # near upright the residual fades out and the base acts: the certified
        # region is the LQR's about the origin, not the position-free LQR's
        return config.controller.residual_base != "lqr_free"

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        base_systems = {}
        if config.controller.residual_base == "library":
            from .library import Library

            base_ports = Library().add_to(builder, config, sensed)
            base, base_systems = base_ports.virtual_target, base_ports.systems
        else:
            base = add_lqr(builder, config, sensed,
                           position_free=config.controller.residual_base == "lqr_free")
        adder = builder.AddNamedSystem("adder", Adder(2, 3))
        builder.Connect(base, adder.get_input_port(0))
        lift = builder.AddNamedSystem(
            "residual_to_virtual", MatrixGain(np.vstack([np.eye(2), np.zeros((1, 2))])))
        builder.Connect(lift.get_output_port(), adder.get_input_port(1))
        ports = ControllerPorts(virtual_target=adder.get_output_port(),
                                systems=dict(base_systems))
        c = config.controller
        if self.policy is None:
            hold = builder.AddNamedSystem("residual_hold", GatedResidualHold(
                c.residual_period, c.residual_gate_deg, rate_s=c.residual_gate_rate_s))
            builder.Connect(sensed.observation, hold.GetInputPort("observation"))
            builder.Connect(hold.get_output_port(), lift.get_input_port())
            ports.inputs["residual"] = hold.GetInputPort("u")
        else:
            # torch (heavy, 2 s) loads only where a policy runs: the commands
            # list the controllers without it.
            from ..policy import PolicySystem, load_policy

            loaded = (load_policy(self.policy) if isinstance(self.policy, (str, Path))
                      else self.policy)
            trained_on = getattr(loaded, "residual_base", "lqr")
            if trained_on != c.residual_base:
                from ..policy_file import PolicyFileError

                raise PolicyFileError(
                    f"the policy was trained on top of the {trained_on} controller, and "
                    f"controller.residual_base is {c.residual_base!r}: give a --config with "
                    f"residual_base: {trained_on}")
            policy = builder.AddNamedSystem("policy", PolicySystem(loaded, config))
            builder.Connect(sensed.observation, policy.get_input_port(0))
            builder.Connect(policy.get_output_port(0), lift.get_input_port())
            ports.systems["policy"] = policy
        return ports

    def reset(self, ports) -> None:
        if "policy" in ports.systems:
            ports.systems["policy"].reset_failure()
        if "library" in ports.systems:  # controller.residual_base: library
            from .library import Library

            Library().reset(ports)

    def stats(self, ports) -> dict | None:
        if "library" in ports.systems:
            from .library import Library

            return Library().stats(ports)
        return None

    def failure(self, ports) -> str | None:
        policy = ports.systems.get("policy")
        return "policy_nan" if policy is not None and policy.failed else None

    def symmetry_refusal(self, config) -> str | None:
        if config.controller.residual_wedge_deg is None:
            return ("the policy acts in the robot's frame (controller.residual_wedge_deg "
                    "null), which need not be symmetric")
        return None

    @property
    def policy_path(self) -> str | None:
        if isinstance(self.policy, (str, Path)):
            return str(self.policy)
        return None
