"""The controllers' building blocks: the LQR design, the MPC's problem,
omniwheel kinematics, motor drives, holds and the residual gate.  The
controllers themselves, which put them together, are ``controllers/``."""

from .kinematics import omni_jacobian, virtual_from_motor, virtual_gain_factor
from .lqr import LqrDesign, build_design_model, design_lqr
from .motors import MotorDrives, saturate, torque_bounds
from .residual_gate import GatedResidualHold, residual_gate
from .sample_hold import SampleAndHold

__all__ = [
    "GatedResidualHold",
    "LqrDesign",
    "MotorDrives",
    "SampleAndHold",
    "build_design_model",
    "design_lqr",
    "omni_jacobian",
    "residual_gate",
    "saturate",
    "torque_bounds",
    "virtual_from_motor",
    "virtual_gain_factor",
]
