"""The 3-D robot: generated SDF, structure, mass properties, contact set-up."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ballbot_drake import sdf
from ballbot_drake.model import add_ball_alone, build_plant_only
from ballbot_drake.planar import planar_params
from ballbot_drake.recovery import settled_state


def test_committed_sdf_is_current():
    assert sdf.SDF_PATH.read_text() == sdf.make_sdf(), (
        "models/ballbot.sdf is stale: run `python -m ballbot_drake.sdf`")


@pytest.fixture(scope="module")
def plant_model(config):
    builder, model = build_plant_only(config)
    return builder.Build(), model


def test_structure(config, plant_model):
    _, model = plant_model
    plant = model.plant
    robot = config.robot
    n_rollers = 3 * robot.roller_rows * robot.rollers_per_row
    assert robot.roller_rows >= 2
    assert plant.num_bodies() == 1 + 2 + 3 + n_rollers  # world, ball, body, hubs
    # Only the three hubs are actuated, with rotor inertia and gear ratio.
    assert plant.num_actuators() == 3
    for i in range(3):
        actuator = plant.GetJointActuatorByName(f"wheel{i}")
        assert actuator.joint().name() == f"wheel{i}"
        assert actuator.default_gear_ratio() == config.motor.gear_ratio
        assert actuator.default_rotor_inertia() == config.motor.rotor_inertia
    # Ball and body are free bodies.
    assert model.ball.is_floating_base_body() and model.body.is_floating_base_body()


def test_wheel_geometry(config):
    robot = config.robot
    for w, az in zip(sdf.wheel_geometry(robot), (90, 210, 330)):
        assert math.degrees(w.azimuth) == pytest.approx(az)
        # Contact 45 degrees from the ball's top; axle perpendicular to it.
        assert math.degrees(math.acos(w.contact_dir[2])) == pytest.approx(45)
        assert abs(w.axle @ w.contact_dir) < 1e-12
    layout = sdf.roller_layout(robot)
    rows = {r.row for r in layout}
    assert len(rows) == robot.roller_rows >= 2
    # The rows are staggered: no two rollers share an angle.
    angles = sorted(round(math.degrees(r.angle), 6) for r in layout)
    assert len(set(angles)) == len(angles)
    # The rolling radius varies by 0.28 mm (0.5 %) as contact passes between
    # rollers with 3 a row (0.07 mm with 5).
    assert sdf.rim_radius_variation(robot) < 3e-4


def test_mass_properties_match_rezero(config):
    params = planar_params(config)
    assert params.m_body == pytest.approx(config.robot.mass_above_ball)
    assert params.l == pytest.approx(config.robot.com_height, abs=1e-6)
    assert 0.3 < params.I_body < 1.0


def test_self_collisions_filtered_and_contacts_as_designed(config, plant_model):
    diagram, model = plant_model
    plant, scene_graph = model.plant, model.scene_graph
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, settled_state(config).q)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()

    def body_name(geometry_id):
        return plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id)).name()

    pairs = {tuple(sorted((body_name(p.id_A), body_name(p.id_B))))
             for p in query.ComputePointPairPenetration()}
    pairs.discard(("ball", "world"))  # hydroelastic, tested below
    # Settled: only roller-ball point contacts, on all three wheels.
    assert pairs and all(a == "ball" and "roller" in b for a, b in pairs)
    assert {b[5] for _, b in pairs} == {"0", "1", "2"}
    # Every pair inside the robot (body, hubs, rollers) is filtered.
    robot_ids = [g for b in plant.GetBodyIndices(model.body.model_instance())
                 if plant.get_body(b).name() != "ball"
                 for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]
    assert len(robot_ids) > 10
    for i, a in enumerate(robot_ids):
        for b in robot_ids[i + 1:]:
            assert inspector.CollisionFiltered(a, b)


def test_ball_floor_contact_is_hydroelastic(config):
    from pydrake.geometry import HydroelasticContactRepresentation

    builder = DiagramBuilder()
    plant, scene_graph, ball = add_ball_alone(builder, config)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, ball,
                          RigidTransform([0, 0, config.robot.ball_radius - 0.001]))
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    surfaces = query.ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon)
    assert len(surfaces) == 1 and surfaces[0].total_area() > 0


def test_ball_alone_rests_still(config):
    builder = DiagramBuilder()
    plant, _, ball = add_ball_alone(builder, config)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    R = config.robot.ball_radius
    plant.SetFreeBodyPose(context, ball, RigidTransform([0.0, 0.0, R]))
    simulator.AdvanceTo(1.0)  # settles into the floor
    p0 = plant.EvalBodyPoseInWorld(context, ball).translation().copy()
    simulator.AdvanceTo(3.0)
    p1 = plant.EvalBodyPoseInWorld(context, ball).translation()
    v = plant.EvalBodySpatialVelocityInWorld(context, ball)
    assert np.linalg.norm(p1 - p0) < 1e-6
    assert np.linalg.norm(v.translational()) < 1e-5
    assert np.linalg.norm(v.rotational()) < 1e-4
    # Sunk by its weight into the compliant ball, a millimetre or two.
    assert 0.0002 < R - p1[2] < 0.004


def test_ball_alone_rolls_straight_and_slows_gently_in_every_direction(config):
    from pydrake.multibody.math import SpatialVelocity

    R, speed = config.robot.ball_radius, 0.5
    along = []
    for heading in (0.0, 30.0, 45.0, 90.0):
        builder = DiagramBuilder()
        plant, _, ball = add_ball_alone(builder, config)
        simulator = Simulator(builder.Build())
        context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        plant.SetFreeBodyPose(context, ball, RigidTransform([0.0, 0.0, R]))
        simulator.AdvanceTo(0.5)
        d = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0])
        plant.SetFreeBodySpatialVelocity(
            context, ball, SpatialVelocity(np.cross([0.0, 0.0, 1.0], d) * speed / R, speed * d))
        simulator.AdvanceTo(1.5)
        v = plant.EvalBodySpatialVelocityInWorld(context, ball).translational()
        along.append(v @ d)
        # It keeps its line (measured: 3e-5 m/s sideways at most, at 0 deg).
        assert abs(np.cross(d, v)[2]) < 1e-3, heading
    # Rolling resistance of about 1 % of its weight: 0.5 m/s loses < 0.2 m/s
    # in a second, the same in every direction (measured 0.4482-0.4483 m/s;
    # the 0.04 m mesh in Drake's pose rolled 0.5 % farther one way than another).
    assert all(0.3 < a < speed for a in along), along
    assert max(along) - min(along) < 1e-3, along


def _falling_robot_state(config, before_finalize=None) -> np.ndarray:
    """The plant's state after 0.2 s of the settled robot tilted by 5 degrees,
    its drives off (no controller), from ``add_ballbot``."""
    from ballbot_drake.model import add_ballbot
    from ballbot_drake.recovery import apply_initial_tilt

    builder = DiagramBuilder()
    model = add_ballbot(builder, config, before_finalize)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = model.plant.GetMyMutableContextFromRoot(context)
    port = model.actuation_input  # the plant's own, or its sub-diagram's
    port.FixValue(port.get_system().GetMyMutableContextFromRoot(context), np.zeros(3))
    apply_initial_tilt(model.plant, plant_context, settled_state(config), 30.0, 5.0)
    simulator.AdvanceTo(0.2)
    return model.plant.GetPositionsAndVelocities(plant_context).copy()


def test_a_cloned_plant_simulates_as_one_built_directly(config):
    """add_ballbot clones the plant from a prototype (the ball's contact mesh
    is made once per config); with ``before_finalize`` it builds it in the
    builder itself.  The two move alike to the bit."""
    np.testing.assert_array_equal(_falling_robot_state(config),
                                  _falling_robot_state(config, lambda plant: None))


def test_the_prototype_follows_the_sections_the_plant_is_made_of(config):
    """Configs that differ outside robot, contact and motor share a plant;
    a truth factor (applied to those sections) gives another."""
    import copy

    from ballbot_drake.model import add_ballbot
    from ballbot_drake.params import truth_config

    def body_mass(cfg):
        model = add_ballbot(DiagramBuilder(), truth_config(cfg))
        plant = model.plant
        return sum(plant.get_body(i).default_mass()
                   for i in plant.GetBodyIndices(model.body.model_instance())
                   if plant.get_body(i).name() != "ball")

    other_episode = copy.deepcopy(config)
    other_episode.episode.duration = 2.0
    heavier = copy.deepcopy(config)
    heavier.truth.body_mass = 1.2
    assert body_mass(other_episode) == body_mass(config)
    assert body_mass(heavier) == pytest.approx(1.2 * body_mass(config), rel=1e-9)
