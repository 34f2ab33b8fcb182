"""One recovery episode: initial tilt (alpha, beta), simulate, judge.

Conventions (DESIGN.md): world z up; alpha is the tilt direction from world
+x about +z, beta the angle between the body axis and world z.  An episode
starts from a *settled* robot (ball and rollers sunk into their contacts,
everything at rest), rotated about the ball centre by beta toward alpha, with
every velocity zero.  It ends "fell" as soon as beta passes the fall angle or
the ball leaves the wheels (the body origin, which is the ball centre, moves
away from it), else "recovered" if beta is near upright at the end.

``EpisodeRunner`` builds the diagram and simulator once and runs many
episodes on it (maps and training reuse one); ``run_episode`` is the
one-shot form.
"""

import copy
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from . import controllers
from .controllers import Controller, ControllerError
from .diagram import add_controlled_ballbot, export_ports
from .estimator import StateIndex, inclination
from .params import Config, EpisodeParams, GymParams, MpcParams, dump_config, truth_config
from .settled import settled_region

MAX_BETA_DEG = 60.0
SETTLED_CHECK_PERIOD = 0.05  # s, how often a run that may stop when settled checks
LOG_PERIOD = 0.01  # s, the time series kept for plots


class EpisodeInputError(ValueError):
    """An impossible initial tilt, duration or controller."""


def check_episode_args(controller: "str | Controller", alpha_deg: float, beta_deg: float,
                       duration_s: float) -> None:
    if not isinstance(controller, Controller):
        try:
            controllers.get(controller)
        except ControllerError as err:
            raise EpisodeInputError(str(err)) from None
    for name, value in (("alpha", alpha_deg), ("beta", beta_deg),
                        ("duration", duration_s)):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise EpisodeInputError(f"{name} must be a finite number, got {value!r}")
    if not 0 <= beta_deg <= MAX_BETA_DEG:
        raise EpisodeInputError(
            f"beta must lie in [0, {MAX_BETA_DEG:g}] degrees, got {beta_deg:g}"
        )
    if duration_s <= 0:
        raise EpisodeInputError(f"duration must be positive, got {duration_s:g}")


def tilt_rotation(alpha_deg: float, beta_deg: float) -> RotationMatrix:
    """Rotation by beta about the horizontal axis perpendicular to alpha.

    It takes the body axis (world z) to (sin b cos a, sin b sin a, cos b).
    """
    a, b = math.radians(alpha_deg), math.radians(beta_deg)
    axis = np.array([-math.sin(a), math.cos(a), 0.0])
    return RotationMatrix(AngleAxis(b, axis))


def cos_tilt(q_body) -> float:
    """cos(beta) = body z . world z, from the body's (unnormalised) quaternion
    (w, x, y, z); NaN if the state is."""
    qw, qx, qy, qz = q_body
    return 1.0 - 2.0 * (qx * qx + qy * qy) / (qw * qw + qx * qx + qy * qy + qz * qz)


class FallDetector:
    """Judges the plant's positions q: "tilt", "ball_out" or None.

    It runs often (``EpisodeMonitor``), so it works on Python floats (the
    same double arithmetic as ``cos_tilt`` on NumPy's, in the same order, at
    a fraction of the cost per element).  The plant's positions q, or its
    whole state [q, v]: the positions come first."""

    def __init__(self, index: StateIndex, config: Config):
        self._body = slice(index.body_q, index.body_q + 7)  # quaternion, position
        self._ball = slice(index.ball_q + 4, index.ball_q + 7)  # position
        self._cos_fall = math.cos(math.radians(config.episode.fall_angle_deg))
        self._offset_limit_sq = config.episode.ball_offset_limit ** 2

    def __call__(self, x: np.ndarray) -> str | None:
        qw, qx, qy, qz, bx, by, bz = x[self._body].tolist()
        norm_sq = qw * qw + qx * qx + qy * qy + qz * qz
        # not >=: also catches NaN (and a zero quaternion, as NumPy's 0/0 would)
        if not (norm_sq > 0.0 and 1.0 - 2.0 * (qx * qx + qy * qy) / norm_sq >= self._cos_fall):
            return "tilt"
        px, py, pz = x[self._ball].tolist()
        dx, dy, dz = bx - px, by - py, bz - pz
        if dx * dx + dy * dy + dz * dz > self._offset_limit_sq:
            return "ball_out"
        return None


class EpisodeMonitor(LeafSystem):
    """Ends an episode once its outcome is known, from periodic events at the
    balance loop's rate (``controller.period``), not at every plant step
    (there a Python callback cost a few per cent of a recovery,
    docs/time_step.md#speed):

    - a fall, ``FallDetector`` on the plant's state, every ``period``
      (while ``check_fall``); ``fall`` is then (reason, time);
    - with ``region`` set (``settled.SettledRegion``), every
      SETTLED_CHECK_PERIOD whether the planar state is in it; ``settled_at``
      is then the time.

    Either returns ``ReachedTermination``, which ends ``AdvanceTo``.  Set the
    attributes, and ``reset()``, before each episode.  A fall is caught
    within one balance period of the plant step where it happens (35 degrees
    of tilt, or the ball off the wheels: no robot comes back from there).
    """

    def __init__(self, detector: "FallDetector", period: float, state_size: int):
        super().__init__()
        self._detector = detector
        self._state = self.DeclareVectorInputPort("plant_state", state_size)
        self._planar = self.DeclareVectorInputPort("planar_state", 8)
        self.DeclarePeriodicPublishEvent(period, period, self._check_fall)
        self.DeclarePeriodicPublishEvent(SETTLED_CHECK_PERIOD, SETTLED_CHECK_PERIOD,
                                         self._check_settled)
        self.check_fall = True
        self.region = None
        self.reset()

    def reset(self) -> None:
        self.fall = None
        self.settled_at = None

    def _check_fall(self, context):
        if not self.check_fall or self.fall is not None:
            return EventStatus.DidNothing()
        reason = self._detector(self._state.Eval(context))
        if reason is None:
            return EventStatus.DidNothing()
        self.fall = (reason, context.get_time())
        return EventStatus.ReachedTermination(self, reason)

    def _check_settled(self, context):
        if self.region is None or self.fall is not None:
            return EventStatus.DidNothing()
        if self.region.contains(self._planar.Eval(context)):
            self.settled_at = context.get_time()
            return EventStatus.ReachedTermination(self, "settled")
        return EventStatus.DidNothing()


def add_episode_monitor(builder: DiagramBuilder, handles, config: Config) -> EpisodeMonitor:
    """An ``EpisodeMonitor`` on the plant's state and the estimator's planar state."""
    plant = handles.model.plant
    index = StateIndex(plant, handles.model.ball, handles.model.body)
    monitor = builder.AddNamedSystem("episode_monitor", EpisodeMonitor(
        FallDetector(index, config), config.controller.period,
        plant.num_positions() + plant.num_velocities()))
    builder.Connect(handles.model.state_output, monitor.GetInputPort("plant_state"))
    builder.Connect(handles.estimator.GetOutputPort("planar_state"),
                    monitor.GetInputPort("planar_state"))
    return monitor


def apply_initial_tilt(plant, plant_context, settled: "SettledState", alpha_deg: float,
                       beta_deg: float) -> None:
    """Sets the settled robot with its body rotated by beta toward alpha, at rest."""
    plant.SetPositions(plant_context, settled.q)
    plant.SetVelocities(plant_context, np.zeros(plant.num_velocities()))
    ball, body = plant.GetBodyByName("ball"), plant.GetBodyByName("body")
    X_WBall = plant.GetFreeBodyPose(plant_context, ball)
    R = tilt_rotation(alpha_deg, beta_deg)
    p_body = X_WBall.translation() + R.multiply(settled.body_offset)
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(R, p_body))


@dataclass
class Trajectory:
    """The logged time series of an episode (every LOG_PERIOD seconds)."""

    time: np.ndarray
    tilt_x: np.ndarray  # rad, toward +x
    tilt_y: np.ndarray  # rad, toward +y
    beta: np.ndarray  # rad
    motor_speed: np.ndarray  # 3 x N, rad/s at the wheel
    motor_torque: np.ndarray  # 3 x N, N m at the wheel
    ball_xy: np.ndarray  # 2 x N, m


@dataclass
class EpisodeResult:
    controller: str
    alpha_deg: float
    beta_deg: float
    duration_s: float
    recovered: bool
    fell: bool
    fall_reason: str | None  # "tilt" or "ball_out"
    fall_time_s: float | None
    max_tilt_deg: float
    final_tilt_deg: float
    settle_time_s: float | None  # beta below settle angle from then on
    sim_time_s: float
    wall_s: float
    real_time_factor: float
    policy_failed: bool = False  # the controller stopped the episode (a non-finite action)
    settled_at_s: float | None = None  # stopped then, in the settled region (run's doc)
    # The controller's own figures (``Controller.stats``): the MPC's solves
    # and the library's updates and plan switches, their wall time in ms
    # (median, p95, max), failures; None for controllers without any
    controller_stats: dict | None = None
    trajectory: Trajectory | None = field(default=None, repr=False)

    def summary(self) -> dict:
        """The JSON-able fields (everything but the trajectory)."""
        out = asdict(self)
        out.pop("trajectory")
        return out


class EpisodeRunner:
    """A diagram and simulator built once, for many episodes."""

    def __init__(self, config: Config, controller: "str | Controller", policy=None,
                 meshcat=None, log: bool = True, attach=None):
        """``controller``: a registered name (``controllers.names()``; with
        ``policy`` for "compound") or a ``Controller``.  ``attach(builder,
        handles)``, with controller "external": adds a controller of your own
        and connects it to ``handles.residual_input`` (the virtual-wheel
        targets) and whatever it reads."""
        try:
            if attach is not None:  # the option of a controller wired from outside
                if not isinstance(controller, str) or policy is not None:
                    raise ControllerError("attach goes with a controller's name alone")
                cls = controllers.get(controller)
                if "attach" not in getattr(cls, "__dataclass_fields__", {}):
                    raise ControllerError(f"the {controller} controller takes no attach")
                controller = cls(attach=attach)
            controller = controllers.make(controller, policy)
        except ControllerError as err:
            raise EpisodeInputError(str(err)) from None
        refusal = controller.episode_refusal()
        if refusal is not None:
            raise EpisodeInputError(refusal)
        self.config = config
        self.controller = controller.name
        self.meshcat = meshcat
        builder = DiagramBuilder()
        self.handles = add_controlled_ballbot(builder, config, controller, meshcat=meshcat)
        controller.connect(builder, self.handles)
        export_ports(builder, self.handles)
        self._monitor = add_episode_monitor(builder, self.handles, config)
        self._loggers = {}
        if log:
            h = self.handles
            self._loggers = {
                "tilt": LogVectorOutput(h.estimator.GetOutputPort("tilt"), builder,
                                        LOG_PERIOD),
                "speed": LogVectorOutput(h.motor_speed.get_output_port(), builder,
                                         LOG_PERIOD),
                "torque": LogVectorOutput(h.motor_torque, builder, LOG_PERIOD),
                "state": LogVectorOutput(h.estimator.GetOutputPort("planar_state"),
                                         builder, LOG_PERIOD),
            }
        self.diagram = builder.Build()
        self.diagram.set_name(f"ballbot_{controller.name}")
        self.plant = self.handles.model.plant
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self._plant_context = self.plant.GetMyContextFromRoot(self.context)
        self._index = StateIndex(self.plant, self.handles.model.ball,
                                 self.handles.model.body)
        self._settled = settled_state(config)
        self._fall = None
        self._detector = FallDetector(self._index, config)
        # The region where an episode may stop as recovered (settled.py).
        self._region = settled_region(config)
        self._settled_at = None

    # --- initial state -------------------------------------------------
    def set_initial_state(self, alpha_deg: float, beta_deg: float) -> None:
        """Settled robot, body rotated about the ball centre, at rest."""
        self.context.SetTime(0.0)
        self.diagram.SetDefaultContext(self.context)
        apply_initial_tilt(self.plant, self.plant.GetMyMutableContextFromRoot(self.context),
                           self._settled, alpha_deg, beta_deg)
        for logger in self._loggers.values():
            logger.FindMutableLog(self.context).Clear()

    # --- the episode ------------------------------------------------------
    def _plant_positions(self) -> np.ndarray:
        return self.plant.GetPositions(self._plant_context)

    def fall_reason(self, q: np.ndarray) -> str | None:
        """"tilt", "ball_out" or None for the plant's positions q."""
        return self._detector(q)

    def run(self, alpha_deg: float, beta_deg: float, duration_s: float | None = None,
            stop_on_fall: bool = True, record: bool = False,
            stop_when_settled: bool = False) -> EpisodeResult:
        """One episode.  ``record``: keep a Meshcat animation (needs meshcat).
        ``stop_when_settled``: a recovery ends, recovered, once the state is in
        the LQR's region of attraction (``settled.settled_region``; for the
        nominal robot with ``episode.settled_tilt_deg`` > 0, else no effect):
        its outcome is the full-length one's, its trajectory shorter."""
        duration_s = self.config.episode.duration if duration_s is None else duration_s
        check_episode_args(self.handles.controller, alpha_deg, beta_deg, duration_s)
        self.set_initial_state(alpha_deg, beta_deg)
        visualizer = self.handles.visualizer
        if record:
            if visualizer is None:
                raise ValueError("recording needs a runner built with meshcat")
            visualizer.DeleteRecording()
            visualizer.StartRecording(set_transforms_while_recording=False)
        h = self.handles
        h.controller.reset(h.controller_ports)
        if self.handles.push_system is not None and self.config.truth.push_along_alpha:
            self.handles.push_system.set_direction(alpha_deg)
        monitor = self._monitor
        monitor.reset()
        monitor.check_fall = stop_on_fall
        monitor.region = (self._region if stop_on_fall and stop_when_settled
                          and h.controller.settled_stop(self.config) else None)
        self.simulator.Initialize()
        start = time.perf_counter()
        self.simulator.AdvanceTo(duration_s)
        self._fall, self._settled_at = monitor.fall, monitor.settled_at
        failure = h.controller.failure(h.controller_ports)
        if failure is not None:
            self._fall = (failure, self.context.get_time())
        wall = time.perf_counter() - start
        if record:
            visualizer.StopRecording()
            visualizer.PublishRecording()
        if not stop_on_fall and self._fall is None:
            reason = self.fall_reason(self._plant_positions())
            if reason:
                self._fall = (reason, duration_s)
        return self._result(alpha_deg, beta_deg, duration_s, wall, failure is not None)

    def _result(self, alpha_deg, beta_deg, duration_s, wall, policy_failed):
        ep = self.config.episode
        sim_time = self.context.get_time()
        traj = self.trajectory() if self._loggers else None
        x = self._plant_positions()
        final_beta = math.degrees(inclination(self._index.body_rotation(x)))
        if traj is not None and traj.beta.size:
            betas = np.degrees(traj.beta)
            max_tilt = float(max(betas.max(), final_beta))
            above = np.nonzero(betas >= ep.settle_angle_deg)[0]
            settle = None
            if self._fall is None:
                settle = 0.0 if above.size == 0 else float(traj.time[above[-1]] + LOG_PERIOD)
                if self._settled_at is not None:
                    # Stopped in the settled region: known only if it was
                    # below the settle angle by then.
                    if final_beta >= ep.settle_angle_deg:
                        settle = None
                elif settle > sim_time - ep.settle_time:
                    settle = None
        else:
            max_tilt, settle = float(max(beta_deg, final_beta)), None
        fell = self._fall is not None
        # Stopped in the settled region: the LQR brings it to rest from there.
        recovered = (not fell) and (self._settled_at is not None
                                    or final_beta < ep.recovered_angle_deg)
        return EpisodeResult(
            controller=self.controller,
            alpha_deg=float(alpha_deg),
            beta_deg=float(beta_deg),
            duration_s=float(duration_s),
            recovered=bool(recovered),
            fell=bool(fell),
            fall_reason=self._fall[0] if fell else None,
            fall_time_s=float(self._fall[1]) if fell else None,
            max_tilt_deg=max_tilt,
            final_tilt_deg=float(final_beta),
            settle_time_s=settle,
            sim_time_s=float(sim_time),
            wall_s=float(wall),
            real_time_factor=float(sim_time / wall) if wall > 0 else float("inf"),
            policy_failed=bool(policy_failed),
            settled_at_s=self._settled_at,
            controller_stats=self.handles.controller.stats(self.handles.controller_ports),
            trajectory=traj,
        )

    def trajectory(self) -> Trajectory:
        tilt = self._loggers["tilt"].FindLog(self.context)
        speed = self._loggers["speed"].FindLog(self.context)
        torque = self._loggers["torque"].FindLog(self.context)
        state = self._loggers["state"].FindLog(self.context)
        R = self.config.robot.ball_radius
        return Trajectory(
            time=tilt.sample_times().copy(),
            tilt_x=tilt.data()[0].copy(),
            tilt_y=tilt.data()[1].copy(),
            beta=tilt.data()[2].copy(),
            motor_speed=speed.data().copy(),
            motor_torque=torque.data().copy(),
            ball_xy=R * state.data()[[0, 4]].copy(),
        )


def run_episode(config: Config, controller: str, alpha_deg: float, beta_deg: float,
                duration_s: float, policy=None) -> dict:
    """Runs one recovery and returns its summary (see EpisodeResult)."""
    check_episode_args(controller, alpha_deg, beta_deg, duration_s)
    runner = EpisodeRunner(config, controller, policy)
    return runner.run(alpha_deg, beta_deg, duration_s).summary()


def replay_html(config: Config, controller: str, alpha_deg: float, beta_deg: float,
                duration_s: float, policy=None) -> tuple[EpisodeResult, str]:
    """Runs one recovery with Meshcat and returns (result, self-contained HTML)."""
    meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    runner = EpisodeRunner(config, controller, policy, meshcat=meshcat)
    # Look at the robot from the side, slightly above; the floor is drawn by
    # the model, so Meshcat's own grid is hidden.
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetCameraPose(camera_in_world=[1.1, -1.5, 0.8], target_in_world=[0.0, 0.0, 0.3])
    result = runner.run(alpha_deg, beta_deg, duration_s, record=True)
    return result, meshcat.StaticHtml()


# --- the settled start -------------------------------------------------------

@dataclass(frozen=True)
class SettledState:
    q: np.ndarray  # plant positions, upright, ball centre over the origin
    body_offset: np.ndarray  # body origin minus ball centre, world = body frame


_SETTLED: dict[str, SettledState] = {}
SETTLE_TIME = 0.6  # s of balancing from the unsettled geometry


def settled_state(config: Config) -> SettledState:
    """The upright robot at rest in its contacts (computed once per config).

    Balances the robot with the LQR from its exact geometry for SETTLE_TIME,
    then keeps the sinks of ball and body, zeroes every velocity, puts the
    body exactly upright and the ball back over the origin.
    """
    # The robot settles without sensor noise, delay or push (its factors stay).
    quiet = copy.deepcopy(config)
    t = quiet.truth
    t.tilt_noise_deg = t.rate_noise_deg_s = t.velocity_noise = t.wheel_speed_noise = 0.0
    t.delay_steps, t.push_impulse = 0, 0.0
    # Nor do the MPC's, the episodes' or the gym env's settings play a part:
    # configs that differ there share the settled state.
    quiet.mpc, quiet.episode, quiet.gym = MpcParams(), EpisodeParams(), GymParams()
    key = dump_config(quiet)
    if key in _SETTLED:
        return _SETTLED[key]
    config = quiet
    builder = DiagramBuilder()
    handles = add_controlled_ballbot(builder, config, "lqr")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant = handles.model.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    ball, body = handles.model.ball, handles.model.body
    R = truth_config(config).robot.ball_radius
    plant.SetFreeBodyPose(plant_context, ball, RigidTransform([0, 0, R]))
    plant.SetFreeBodyPose(plant_context, body, RigidTransform([0, 0, R]))
    simulator.AdvanceTo(SETTLE_TIME)
    X_WBall = plant.GetFreeBodyPose(plant_context, ball)
    X_WBody = plant.GetFreeBodyPose(plant_context, body)
    offset_B = X_WBody.rotation().inverse().multiply(
        X_WBody.translation() - X_WBall.translation()
    )
    ball_p = np.array([0.0, 0.0, X_WBall.translation()[2]])
    plant.SetFreeBodyPose(plant_context, ball, RigidTransform(X_WBall.rotation(), ball_p))
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(ball_p + offset_B))
    state = SettledState(q=plant.GetPositions(plant_context).copy(),
                         body_offset=np.asarray(offset_B).copy())
    _SETTLED[key] = state
    return state
