"""The 3-D ballbot: MultibodyPlant and SceneGraph from models/ballbot.sdf.

``add_ballbot(builder, config)`` adds the robot, the floor, the collision
filters and the contact configuration to a DiagramBuilder and returns a
``BallbotModel`` with the plant, the scene graph and the handles that the
rest of the project uses (ball, body, hub joints).
"""

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddCompliantHydroelasticPropertiesForHalfSpace,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import RevoluteJoint, RigidBody
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort

from . import ball_mesh, sdf
from .params import Config, dump_config


@dataclass
class BallbotModel:
    plant: MultibodyPlant
    scene_graph: SceneGraph
    ball: RigidBody
    body: RigidBody
    wheel_joints: list[RevoluteJoint]
    wheel_geometry: list[sdf.WheelGeometry]
    # The ports to wire in the builder the model was added to: the plant's
    # and the scene graph's own, or those of the diagram that holds them.
    state_output: OutputPort
    actuation_input: InputPort
    applied_force_input: InputPort
    contact_results_output: OutputPort
    query_output: OutputPort

    @property
    def num_rollers(self) -> int:
        return self.plant.num_bodies() - 1 - 2 - 3  # world, ball, body, hubs


class _DropHalfSpaceDeformableNote(logging.Filter):
    """Drake notes, on every rigid half space, that deformable bodies will
    not touch it; the project has no deformable bodies, so we drop it."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "not currently supported for deformable contact" not in record.getMessage()


logging.getLogger("drake").addFilter(_DropHalfSpaceDeformableNote())


def plant_config(config: Config) -> MultibodyPlantConfig:
    # Live output ports: the plant then advances with a discrete update, which
    # the Simulator applies after the holds' unrestricted updates of the same
    # instant, so a sample reaches the plant at once (control/sample_hold.py).
    # With Drake's default sampled ports the plant advances with an
    # unrestricted update too, simultaneous with the holds': the plant would
    # read the previous sample, a latency of one plant step.  (Live ports are
    # also cheaper here: nothing in the loop reads the plant's contact results
    # or reaction forces, which sampling computes every step.)
    return MultibodyPlantConfig(
        time_step=config.contact.time_step,
        use_sampled_output_ports=False,
        contact_model="hydroelastic_with_fallback",
        discrete_contact_approximation=config.contact.discrete_contact_approximation,
        sap_near_rigid_threshold=config.contact.sap_near_rigid_threshold,
    )


def _partner_friction(pair: float, mine: float) -> float:
    """Friction a partner needs so that Drake's 2ab/(a+b) gives ``pair``."""
    if 2 * mine <= pair:
        raise ValueError(
            f"cannot reach a pair friction of {pair} with a ball friction of {mine}"
        )
    return pair * mine / (2 * mine - pair)


def add_ballbot(builder: DiagramBuilder, config: Config,
                before_finalize: Callable[[MultibodyPlant], None] | None = None
                ) -> BallbotModel:
    """Adds plant, scene graph, floor and filters; finalises the plant.

    ``before_finalize(plant)`` may add joints or welds first (tests use it to
    hold the body or pin the ball); the plant and scene graph are then added
    to ``builder`` itself.  Without it they come as one diagram, named
    "ballbot_plant", cloned from a prototype built once per config: Drake
    makes the ball's contact mesh (8192 tetrahedra) as the geometry is
    registered, 0.17 s of a 0.18 s build, and a clone copies it in 0.01 s.
    Wire the model through its ports (``BallbotModel.state_output`` ...),
    which are the sub-diagram's there.
    """
    if before_finalize is not None:
        return _add_plant(builder, config, before_finalize)
    # The plant is made of these three sections alone (sdf.make_sdf, and
    # here): configs that differ elsewhere share a prototype.
    prototype = _prototype(dump_config(Config(robot=config.robot, contact=config.contact,
                                              motor=config.motor)))
    plant_diagram = builder.AddNamedSystem("ballbot_plant", prototype.Clone())
    plant = plant_diagram.GetSubsystemByName("plant")
    ports = {name: (plant_diagram.GetOutputPort(name) if name.endswith("output")
                    else plant_diagram.GetInputPort(name)) for name in _PORTS}
    return BallbotModel(
        plant=plant,
        scene_graph=plant_diagram.GetSubsystemByName("scene_graph"),
        ball=plant.GetBodyByName("ball"),
        body=plant.GetBodyByName("body"),
        wheel_joints=[plant.GetJointByName(f"wheel{i}") for i in range(3)],
        wheel_geometry=sdf.wheel_geometry(config.robot),
        **ports,
    )


_PORTS = ("state_output", "actuation_input", "applied_force_input",
          "contact_results_output", "query_output")


@functools.lru_cache(maxsize=8)
def _prototype(config_yaml: str):
    """The diagram of plant and scene graph for a config, its ports
    exported under ``_PORTS``' names."""
    config = yaml_load_typed(schema=Config, data=config_yaml)
    builder = DiagramBuilder()
    model = _add_plant(builder, config)
    for name in _PORTS:
        port = getattr(model, name)
        if name.endswith("output"):
            builder.ExportOutput(port, name)
        else:
            builder.ExportInput(port, name)
    diagram = builder.Build()
    diagram.set_name("ballbot_plant")
    return diagram


def _add_plant(builder: DiagramBuilder, config: Config,
               before_finalize: Callable[[MultibodyPlant], None] | None = None
               ) -> BallbotModel:
    plant, scene_graph = AddMultibodyPlant(plant_config(config), builder)
    _add_robot(Parser(plant), config)
    ball = plant.GetBodyByName("ball")
    body = plant.GetBodyByName("body")
    floor = _add_floor(plant, config)
    robot_bodies = [
        plant.get_body(index)
        for index in plant.GetBodyIndices(body.model_instance())
        if plant.get_body(index).name() != "ball"
    ]
    robot_geometries = plant.CollectRegisteredGeometries(robot_bodies)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(robot_geometries)
    )
    _add_ball_mesh(plant, scene_graph, ball, floor, config, robot_geometries)
    if before_finalize is not None:
        before_finalize(plant)
    plant.Finalize()
    joints = [plant.GetJointByName(f"wheel{i}") for i in range(3)]
    return BallbotModel(
        plant=plant,
        scene_graph=scene_graph,
        ball=ball,
        body=body,
        wheel_joints=joints,
        wheel_geometry=sdf.wheel_geometry(config.robot),
        state_output=plant.get_state_output_port(),
        actuation_input=plant.get_actuation_input_port(),
        applied_force_input=plant.get_applied_spatial_force_input_port(),
        contact_results_output=plant.get_contact_results_output_port(),
        query_output=scene_graph.get_query_output_port(),
    )


def _add_robot(parser: Parser, config: Config) -> None:
    """Parses the robot's SDF: the shipped file for the default robot, else
    the one generated for ``config``."""
    if sdf.robot_matches_default(config):
        parser.AddModels(str(sdf.SDF_PATH))
    else:
        parser.AddModelsFromString(sdf.make_sdf(config), "sdf")


def inertial_plant(config: Config) -> tuple[MultibodyPlant, RigidBody, RigidBody]:
    """The robot's bodies and joints alone, finalised: (plant, ball, body).
    No scene graph, so no geometry: its masses and inertias without the
    cost of the ball's contact mesh (0.2 s of a diagram's 0.3 s)."""
    plant = MultibodyPlant(0.0)
    _add_robot(Parser(plant), config)
    plant.Finalize()
    return plant, plant.GetBodyByName("ball"), plant.GetBodyByName("body")


def _add_ball_mesh(plant: MultibodyPlant, scene_graph: SceneGraph, ball: RigidBody,
                   floor, config: Config, robot_geometries: GeometrySet | None = None) -> None:
    """With ``contact.ball_mesh: icosphere``, the ball's compliant geometry
    for the floor: the project's mesh (ball_mesh.py).  The SDF's sphere then
    meets the rollers only (point contact, as with Drake's mesh), the mesh
    the floor only."""
    if not sdf.uses_own_ball_mesh(config):
        return
    contact = config.contact
    props = ProximityProperties()
    # The resolution hint is not used for a .vtk mesh; Drake asks for one.
    AddCompliantHydroelasticProperties(contact.ball_resolution_hint,
                                       contact.ball_hydroelastic_modulus, props)
    AddContactMaterial(
        dissipation=contact.hunt_crossley_dissipation,
        point_stiffness=2 * contact.point_contact_stiffness,
        friction=CoulombFriction(contact.roller_static_friction,
                                 contact.roller_dynamic_friction),
        properties=props,
    )
    shape = ball_mesh.drake_mesh(config.robot.ball_radius, contact.ball_icosphere_frequency)
    mesh_id = plant.RegisterCollisionGeometry(ball, RigidTransform(), shape,
                                              "ball_floor_mesh", props)
    sphere = [g for g in plant.GetCollisionGeometriesForBody(ball) if g != mesh_id]
    declaration = CollisionFilterDeclaration().ExcludeBetween(
        GeometrySet(sphere), GeometrySet(floor))
    if robot_geometries is not None:
        declaration.ExcludeBetween(GeometrySet(mesh_id), robot_geometries)
    scene_graph.collision_filter_manager().Apply(declaration)


def _add_floor(plant: MultibodyPlant, config: Config):
    """Registers the floor (a half space) and returns its geometry id."""
    contact = config.contact
    ball_mu = (contact.roller_static_friction, contact.roller_dynamic_friction)
    friction = CoulombFriction(
        _partner_friction(contact.floor_static_friction, ball_mu[0]),
        _partner_friction(contact.floor_dynamic_friction, ball_mu[1]),
    )
    props = ProximityProperties()
    if contact.ball_floor_contact == "compliant_floor":
        AddCompliantHydroelasticPropertiesForHalfSpace(
            config.robot.ball_radius, contact.ball_hydroelastic_modulus, props)
    else:
        AddRigidHydroelasticProperties(props)
    AddContactMaterial(
        dissipation=contact.hunt_crossley_dissipation,
        point_stiffness=2 * contact.point_contact_stiffness,
        friction=friction,
        properties=props,
    )
    X = RigidTransform()
    floor = plant.RegisterCollisionGeometry(plant.world_body(), X, HalfSpace(), "floor", props)
    plant.RegisterVisualGeometry(
        plant.world_body(),
        RigidTransform([0, 0, -0.005]),
        Box(8.0, 8.0, 0.01),
        "floor_visual",
        np.array([0.82, 0.84, 0.86, 1.0]),
    )
    return floor


def build_plant_only(config: Config):
    """A builder holding just plant and scene graph (tests, benchmarks)."""
    builder = DiagramBuilder()
    model = add_ballbot(builder, config)
    return builder, model


def add_ball_alone(builder: DiagramBuilder, config: Config):
    """The ball on the floor, nothing else: (plant, scene_graph, ball body)."""
    plant, scene_graph = AddMultibodyPlant(plant_config(config), builder)
    Parser(plant).AddModelsFromString(sdf.make_ball_sdf(config), "sdf")
    ball = plant.GetBodyByName("ball")
    _add_ball_mesh(plant, scene_graph, ball, _add_floor(plant, config), config)
    plant.Finalize()
    return plant, scene_graph, plant.GetBodyByName("ball")
