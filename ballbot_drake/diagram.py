"""The closed loop: plant, estimator, LQR, residual, kinematics and motors.

``build_diagram(config, controller, policy=None)`` returns a Drake Diagram::

  plant --state--> estimator --planar_state--> zero-order hold --> LQR (-K)
    ^                  |  observation                                  |
    |                  v                                               v
  motors <-- J <-- adder <----------- residual (policy, or the "residual"
    ^                                  input port the gym adapter drives)
    +-- wheel speeds (from the plant state)

Controllers: "passive" (drives off, zero torque), "lqr" (LQR alone),
"mpc" (the constrained MPC of control/mpc.py in the LQR's place),
"compound" (LQR plus a residual: from ``policy`` when given, else from the
exported "residual" input, the RL action in rad/s of virtual-wheel target
speed, sagittal and coronal; either fades out near upright below
``controller.residual_gate_deg``, see control/residual_gate.py), and
"external" (no LQR: the exported input
"virtual_wheel_target" [sagittal, coronal, yaw] in rad/s drives the motors,
for a controller of your own; see examples/custom_controller.py).

Exported outputs: "plant_state", "observation", "planar_state", "tilt",
"ball_offset", "height", "motor_speed", "motor_target", "motor_torque",
"contact_results"; input "residual" for "compound" without a policy.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    DiscreteTimeDelay,
    MatrixGain,
)

from .control import GatedResidualHold, MotorDrives, SampleAndHold, design_lqr, omni_jacobian
from .estimator import Estimator
from .model import BallbotModel, add_ballbot
from .params import Config, truth_config

CONTROLLERS = ("passive", "lqr", "compound", "mpc")
BUILDABLE = CONTROLLERS + ("external",)


@dataclass
class BallbotHandles:
    """What a builder function added (to wire loggers or extra systems)."""

    model: BallbotModel
    estimator: Estimator
    motor_speed: MatrixGain  # plant state -> the three hub speeds
    motor_target: object  # output source of the three target speeds
    motor_torque: object  # output source of the three torques
    residual_input: object | None  # "residual" or "virtual_wheel_target" input, or None
    policy_system: object | None
    visualizer: MeshcatVisualizer | None = None
    mpc_system: object | None = None  # control.mpc.MpcController for "mpc"
    push_system: object | None = None  # control.truth.Push when config.truth pushes


def wheel_speed_selector(model: BallbotModel) -> np.ndarray:
    """3 x (nq + nv) matrix picking the hub joint speeds from the state."""
    plant = model.plant
    nq, nv = plant.num_positions(), plant.num_velocities()
    S = np.zeros((3, nq + nv))
    for i, joint in enumerate(model.wheel_joints):
        S[i, nq + joint.velocity_start()] = 1.0
    return S


def lqr_gain_matrix(K: np.ndarray) -> np.ndarray:
    """3 x 8: the planar gain in both planes; the yaw wheel target is zero."""
    G = np.zeros((3, 8))
    G[0, 0:4] = -K.ravel()
    G[1, 4:8] = -K.ravel()
    return G


def add_controlled_ballbot(
    builder: DiagramBuilder,
    config: Config,
    controller: str,
    policy=None,
    meshcat: Meshcat | None = None,
) -> BallbotHandles:
    """Adds the robot and its controller to ``builder``; returns handles."""
    if controller not in BUILDABLE:
        raise ValueError(
            f"unknown controller {controller!r}: choose one of {', '.join(BUILDABLE)}"
        )
    if policy is not None and controller != "compound":
        raise ValueError("a policy is only used by the 'compound' controller")
    # The simulated robot (config.truth applied); the controllers below read
    # the nominal config.
    truth = truth_config(config)
    model = add_ballbot(builder, truth)
    plant = model.plant
    estimator = builder.AddNamedSystem(
        "estimator",
        Estimator(plant, model.ball, model.body, config.robot.ball_radius),
    )
    builder.Connect(plant.get_state_output_port(), estimator.get_input_port(0))
    speed = builder.AddNamedSystem("wheel_speed", MatrixGain(wheel_speed_selector(model)))
    builder.Connect(plant.get_state_output_port(), speed.get_input_port())
    sensed = _add_sensors(builder, config, estimator, speed)
    push = None
    if config.truth.push_impulse > 0:
        from .control.truth import Push

        push = builder.AddNamedSystem("push", Push(config.truth, model.body))
        builder.Connect(push.get_output_port(), plant.get_applied_spatial_force_input_port())

    residual_input = None
    policy_system = None
    mpc = None
    if controller == "passive":
        zero = builder.AddNamedSystem("drives_off", ConstantVectorSource(np.zeros(3)))
        builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
        target_source = zero.get_output_port()
        torque_source = zero.get_output_port()
    elif controller == "mpc":
        from .control.mpc import MpcController

        mpc = builder.AddNamedSystem("mpc", MpcController(config))
        builder.Connect(sensed["planar_state"], mpc.GetInputPort("planar_state"))
        builder.Connect(sensed["wheel_speed"], mpc.GetInputPort("wheel_speed"))
        kinematics = builder.AddNamedSystem(
            "omni_kinematics", MatrixGain(omni_jacobian(config.robot)))
        builder.Connect(mpc.get_output_port(), kinematics.get_input_port())
        target_source, torque_source = _add_drives(builder, truth, kinematics, sensed, plant)
    elif controller == "external":
        kinematics = builder.AddNamedSystem(
            "omni_kinematics", MatrixGain(omni_jacobian(config.robot)))
        residual_input = kinematics.get_input_port()
        target_source, torque_source = _add_drives(builder, truth, kinematics, sensed, plant)
    else:
        design = design_lqr(config)
        period = config.controller.period
        hold = builder.AddNamedSystem("sample", SampleAndHold(period, 8))
        builder.Connect(sensed["planar_state"], hold.get_input_port())
        lqr = builder.AddNamedSystem("lqr", MatrixGain(lqr_gain_matrix(design.K)))
        builder.Connect(hold.get_output_port(), lqr.get_input_port())
        kinematics = builder.AddNamedSystem(
            "omni_kinematics", MatrixGain(omni_jacobian(config.robot))
        )
        if controller == "compound":
            adder = builder.AddNamedSystem("adder", Adder(2, 3))
            builder.Connect(lqr.get_output_port(), adder.get_input_port(0))
            lift = builder.AddNamedSystem(
                "residual_to_virtual", MatrixGain(np.vstack([np.eye(2), np.zeros((1, 2))]))
            )
            builder.Connect(lift.get_output_port(), adder.get_input_port(1))
            builder.Connect(adder.get_output_port(), kinematics.get_input_port())
            if policy is None:
                # The action is held for one residual period, like the
                # policy's output below, so gym and diagram rollouts match.
                # It fades near upright like the policy's (control/residual_gate.py).
                hold_residual = builder.AddNamedSystem(
                    "residual_hold", GatedResidualHold(
                        config.controller.residual_period, config.controller.residual_gate_deg,
                        rate_s=config.controller.residual_gate_rate_s))
                builder.Connect(sensed["observation"], hold_residual.GetInputPort("observation"))
                builder.Connect(hold_residual.get_output_port(), lift.get_input_port())
                residual_input = hold_residual.GetInputPort("u")
            else:
                from .policy import PolicySystem, load_policy

                loaded = load_policy(policy) if isinstance(policy, (str, Path)) else policy
                policy_system = builder.AddNamedSystem("policy", PolicySystem(loaded, config))
                builder.Connect(sensed["observation"], policy_system.get_input_port(0))
                builder.Connect(policy_system.get_output_port(0), lift.get_input_port())
        else:
            builder.Connect(lqr.get_output_port(), kinematics.get_input_port())
        target_source, torque_source = _add_drives(builder, truth, kinematics, sensed, plant)

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, model.scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / 50),
        )
    return BallbotHandles(model, estimator, speed, target_source, torque_source,
                          residual_input, policy_system, visualizer, mpc, push)


def _add_sensors(builder, config, estimator, speed) -> dict:
    """The ports the controllers and drives read: the estimator's and the
    measured wheel speeds, through ``NoisySensors`` when config.truth has
    sensor noise."""
    from .control.truth import NoisySensors, has_noise

    ports = {"planar_state": estimator.GetOutputPort("planar_state"),
             "observation": estimator.GetOutputPort("observation"),
             "wheel_speed": speed.get_output_port()}
    if not has_noise(config.truth):
        return ports
    noise = builder.AddNamedSystem("sensor_noise", NoisySensors(
        config.truth, config.controller.period, config.robot.ball_radius))
    for name, port in ports.items():
        builder.Connect(port, noise.GetInputPort(name))
    return {name: noise.GetOutputPort(name) for name in ports}


def _add_drives(builder, truth, kinematics, sensed, plant):
    """Motor drives (the simulated robot's, ``truth``) between the
    kinematics' targets and the plant, the targets ``truth.delay_steps``
    plant steps late."""
    motors = builder.AddNamedSystem("motors", MotorDrives(truth.motor))
    target = kinematics.get_output_port()
    if truth.truth.delay_steps > 0:
        delay = builder.AddNamedSystem("loop_delay", DiscreteTimeDelay(
            truth.contact.time_step, truth.truth.delay_steps, 3))
        builder.Connect(target, delay.get_input_port())
        target = delay.get_output_port()
    builder.Connect(target, motors.GetInputPort("target_speed"))
    builder.Connect(sensed["wheel_speed"], motors.GetInputPort("wheel_speed"))
    builder.Connect(motors.get_output_port(0), plant.get_actuation_input_port())
    return kinematics.get_output_port(), motors.get_output_port(0)


def export_ports(builder: DiagramBuilder, handles: BallbotHandles) -> None:
    plant = handles.model.plant
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    for name in ("observation", "planar_state", "tilt", "ball_offset", "height"):
        builder.ExportOutput(handles.estimator.GetOutputPort(name), name)
    builder.ExportOutput(handles.motor_speed.get_output_port(), "motor_speed")
    builder.ExportOutput(handles.motor_target, "motor_target")
    builder.ExportOutput(handles.motor_torque, "motor_torque")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    if handles.residual_input is not None:
        name = "residual" if handles.residual_input.size() == 2 else "virtual_wheel_target"
        builder.ExportInput(handles.residual_input, name)


def build_diagram(
    config: Config,
    controller: str,
    policy=None,
    meshcat: Meshcat | None = None,
) -> Diagram:
    """The full closed loop as a Diagram with named exported ports.

    ``policy``: a path to a saved policy or a loaded ``Policy`` (compound
    only); without one, "compound" exports the "residual" input port.
    """
    builder = DiagramBuilder()
    handles = add_controlled_ballbot(builder, config, controller, policy, meshcat)
    export_ports(builder, handles)
    diagram = builder.Build()
    diagram.set_name(f"ballbot_{controller}")
    return diagram
