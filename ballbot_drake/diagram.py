"""The closed loop: plant, estimator, a controller, kinematics and motors.

``build_diagram(config, controller, policy=None)`` returns a Drake Diagram::

  plant --state--> estimator --planar_state, observation--> [robot: sensor noise]
    ^                                                              |
    |                                                              v
  motors <-- [robot: delay] <-- omniwheel J <-- virtual-wheel targets <-- controller
    ^
    +-- wheel speeds (from the plant state)

The controller is one of the registry's (``controllers``: "passive", "lqr",
"compound", "mpc", "tracker", "external", and any registered since), given
by name (with ``policy`` for "compound") or as a ``Controller`` instance;
it adds its systems between the sensed signals and the virtual-wheel target
speeds [sagittal, coronal, yaw] in rad/s.  The robot's side (``robot/``:
sensor noise, loop delay, a push) is added from ``config.truth``; the
controllers read the nominal config.

Exported outputs: "plant_state", "observation", "planar_state", "tilt",
"ball_offset", "height", "motor_speed", "motor_target", "motor_torque",
"contact_results"; inputs: those the controller exports ("residual" for
"compound" without a policy, "virtual_wheel_target" for "external").
"""

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from . import controllers
from .control import MotorDrives, omni_jacobian
from .controllers import Controller, ControllerPorts, Sensed
from .estimator import Estimator
from .model import BallbotModel, add_ballbot
from .params import Config, truth_config
from .robot import add_delay, add_push, add_sensors


@dataclass
class BallbotHandles:
    """What a builder function added (to wire loggers or extra systems)."""

    model: BallbotModel
    estimator: Estimator
    motor_speed: MatrixGain  # plant state -> the three hub speeds
    motor_target: object  # output source of the three target speeds
    motor_torque: object  # output source of the three torques
    residual_input: object | None  # the controller's exported input, or None
    controller: Controller
    controller_ports: ControllerPorts
    visualizer: MeshcatVisualizer | None = None
    push_system: object | None = None  # robot.Push when config.truth pushes

    @property
    def policy_system(self):
        """The compound controller's ``PolicySystem`` (None without one)."""
        return self.controller_ports.systems.get("policy")

    @property
    def mpc_system(self):
        """The MPC controller's ``MpcController`` (None for the others)."""
        return self.controller_ports.systems.get("mpc")


def wheel_speed_selector(model: BallbotModel) -> np.ndarray:
    """3 x (nq + nv) matrix picking the hub joint speeds from the state."""
    plant = model.plant
    nq, nv = plant.num_positions(), plant.num_velocities()
    S = np.zeros((3, nq + nv))
    for i, joint in enumerate(model.wheel_joints):
        S[i, nq + joint.velocity_start()] = 1.0
    return S


def add_controlled_ballbot(
    builder: DiagramBuilder,
    config: Config,
    controller: "str | Controller",
    policy=None,
    meshcat: Meshcat | None = None,
) -> BallbotHandles:
    """Adds the robot and its controller to ``builder``; returns handles."""
    controller = controllers.make(controller, policy)
    # The simulated robot (config.truth applied); the controller reads the
    # nominal config.
    truth = truth_config(config)
    model = add_ballbot(builder, truth)
    plant = model.plant
    estimator = builder.AddNamedSystem(
        "estimator",
        Estimator(plant, model.ball, model.body, config.robot.ball_radius),
    )
    builder.Connect(model.state_output, estimator.get_input_port(0))
    speed = builder.AddNamedSystem("wheel_speed", MatrixGain(wheel_speed_selector(model)))
    builder.Connect(model.state_output, speed.get_input_port())
    sensed = Sensed(**add_sensors(builder, config, {
        "planar_state": estimator.GetOutputPort("planar_state"),
        "observation": estimator.GetOutputPort("observation"),
        "wheel_speed": speed.get_output_port()}))
    push = add_push(builder, config.truth, model.applied_force_input, model.body)

    ports = controller.add_to(builder, config, sensed)
    if ports.virtual_target is None:  # drives off
        zero = builder.AddNamedSystem("drives_off", ConstantVectorSource(np.zeros(3)))
        builder.Connect(zero.get_output_port(), model.actuation_input)
        target_source = torque_source = zero.get_output_port()
    else:
        target_source, torque_source = _add_drives(builder, config, truth, ports.virtual_target,
                                                   sensed, model.actuation_input)
    inputs = list(ports.inputs.values())
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, model.query_output, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / 50),
        )
    return BallbotHandles(model, estimator, speed, target_source, torque_source,
                          inputs[0] if inputs else None, controller, ports, visualizer, push)


def _add_drives(builder, config, truth, virtual_target, sensed, actuation_input):
    """The omniwheel kinematics (virtual-wheel to motor speeds) and the motor
    drives (the simulated robot's, ``truth``) between the controller's targets
    and the plant, the targets ``truth.delay_steps`` plant steps late; returns
    the (target, torque) output ports."""
    kinematics = builder.AddNamedSystem("omni_kinematics",
                                        MatrixGain(omni_jacobian(config.robot)))
    builder.Connect(virtual_target, kinematics.get_input_port())
    motors = builder.AddNamedSystem("motors", MotorDrives(truth.motor))
    builder.Connect(add_delay(builder, truth, kinematics.get_output_port()),
                    motors.GetInputPort("target_speed"))
    builder.Connect(sensed.wheel_speed, motors.GetInputPort("wheel_speed"))
    builder.Connect(motors.get_output_port(0), actuation_input)
    return kinematics.get_output_port(), motors.get_output_port(0)


def export_ports(builder: DiagramBuilder, handles: BallbotHandles) -> None:
    model = handles.model
    builder.ExportOutput(model.state_output, "plant_state")
    for name in ("observation", "planar_state", "tilt", "ball_offset", "height"):
        builder.ExportOutput(handles.estimator.GetOutputPort(name), name)
    builder.ExportOutput(handles.motor_speed.get_output_port(), "motor_speed")
    builder.ExportOutput(handles.motor_target, "motor_target")
    builder.ExportOutput(handles.motor_torque, "motor_torque")
    builder.ExportOutput(model.contact_results_output, "contact_results")
    for name, port in handles.controller_ports.inputs.items():
        if port is handles.residual_input:  # (not connected from outside)
            builder.ExportInput(port, name)


def build_diagram(
    config: Config,
    controller: "str | Controller",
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
    diagram.set_name(f"ballbot_{handles.controller.name}")
    return diagram


def plant_of(diagram: Diagram):
    """The MultibodyPlant of a diagram from ``build_diagram`` (it lies in the
    "ballbot_plant" sub-diagram, ``model.add_ballbot``)."""
    return diagram.GetSubsystemByName("ballbot_plant").GetSubsystemByName("plant")
