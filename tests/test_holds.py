"""The holds' samples reach the plant at the instant they are taken.

SampleAndHold (and PolicySystem) sample with an unrestricted update so that a
discrete plant stepping at the same instant uses the new sample.  That holds
only if the plant itself advances with a discrete update, which Drake's
default (sampled output ports) does not: its plant then steps with an
unrestricted update too, simultaneous with the holds', and reads the previous
sample, one plant step of latency.
"""

import copy
import math

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from ballbot_drake.control.sample_hold import SampleAndHold
from ballbot_drake.diagram import build_diagram, plant_of
from ballbot_drake.model import plant_config
from ballbot_drake.recovery import apply_initial_tilt, settled_state


def test_a_sample_acts_from_the_step_it_is_taken(config):
    """A unit mass on a slider pushed by a held force of 1 N (the hold starts
    at 0): with our plant configuration the first step already moves it."""
    h = config.contact.time_step
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config(config), builder)
    mass = plant.AddRigidBody("mass", SpatialInertia(1.0, np.zeros(3), UnitInertia(1, 1, 1)))
    joint = plant.AddJoint(PrismaticJoint("x", plant.world_frame(), mass.body_frame(),
                                          [1.0, 0.0, 0.0]))
    plant.AddJointActuator("push", joint)
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    hold = builder.AddSystem(SampleAndHold(2 * h, 1))
    force = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(force.get_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    speeds = []
    for k in (1, 2, 3):
        simulator.AdvanceTo(k * h)
        speeds.append(plant.GetVelocities(plant_context)[0])
    # 1 N on 1 kg from t = 0: v = t (one step late it would be [0, h, 2h]).
    np.testing.assert_allclose(speeds, [h, 2 * h, 3 * h], rtol=1e-12)


def _velocities_after_one_step(config, controller, residual=None, policy=None, beta=0.0,
                               gate_deg=0.0):
    """All plant velocities after the first plant step from the settled robot
    tilted by beta toward alpha 0.  The residual gate is off unless
    ``gate_deg`` is given (upright it would close; tilted, the drives
    saturate and a residual changes nothing at once)."""
    config = copy.deepcopy(config)
    config.controller.residual_gate_deg = gate_deg
    diagram = build_diagram(config, controller, policy=policy)
    plant = plant_of(diagram)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    apply_initial_tilt(plant, plant.GetMyMutableContextFromRoot(context),
                       settled_state(config), 0.0, beta)
    if residual is not None:
        diagram.GetInputPort("residual").FixValue(context, residual)
    simulator.Initialize()
    simulator.AdvanceTo(config.contact.time_step)
    return plant.GetVelocities(plant.GetMyContextFromRoot(context))


def test_the_residual_reaches_the_robot_in_the_first_plant_step(config):
    """The full compound diagram: a residual fixed at t = 0 already changes the
    state after the first plant step (not only from the second on)."""
    at_rest = _velocities_after_one_step(config, "compound", residual=np.zeros(2))
    pushed = _velocities_after_one_step(config, "compound", residual=np.array([5.0, 0.0]))
    assert np.abs(pushed - at_rest).max() > 1e-3


def test_the_residual_gate_silences_the_residual_upright(config):
    """Upright the gate is closed: the same residual changes nothing; at half
    the gate's angle a quarter of it passes."""
    gate = config.controller.residual_gate_deg
    at_rest = _velocities_after_one_step(config, "compound", residual=np.zeros(2),
                                         gate_deg=gate)
    pushed = _velocities_after_one_step(config, "compound", residual=np.array([5.0, 0.0]),
                                        gate_deg=gate)
    np.testing.assert_array_equal(pushed, at_rest)
    from ballbot_drake.control import residual_gate

    half = math.radians(config.controller.residual_gate_deg / 2)
    assert residual_gate([half, 0.0], config.controller.residual_gate_deg) == pytest.approx(0.25)
    assert residual_gate([0.3, 0.4], config.controller.residual_gate_deg) == 1.0
    assert residual_gate([0.0, 0.0], 0.0) == 1.0  # gate off: the paper's compound


def test_the_policy_acts_in_the_first_plant_step(config, tmp_path, random_policy):
    """PolicySystem samples like the holds: with a policy whose output is far
    from zero, the first plant step already differs from the LQR alone."""
    import gymnasium as gym

    import ballbot_drake.gym_env  # noqa: F401

    env = gym.make("BallbotRecovery-v0")
    policy = random_policy(tmp_path / "p.pt", env, scale=1.0)
    env.close()
    lqr = _velocities_after_one_step(config, "lqr")
    compound = _velocities_after_one_step(config, "compound", policy=policy)
    assert np.abs(compound - lqr).max() > 1e-3


def test_gate_with_a_rate_weight_opens_while_swinging_and_closes_at_rest():
    import math

    from ballbot_drake.control.residual_gate import residual_gate

    upright_swinging = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0]  # 17 deg/s through upright
    assert residual_gate(upright_swinging, 2.0) == 0.0  # tilt alone: closed
    assert residual_gate(upright_swinging, 2.0, rate_s=0.2) == 1.0  # rate-weighted: open
    small = [math.radians(0.5), 0.0, 0.01, 0.0, 0.0, 0.0, 0.0]
    g = residual_gate(small, 2.0, rate_s=0.2)
    assert 0.0 < g < 0.1  # near rest the gate is still quadratic, so the LQR rules
