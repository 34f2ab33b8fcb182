"""The balance controller: LQR design, omniwheel kinematics and motor drives."""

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
