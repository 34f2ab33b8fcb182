"""Every number of the project, typed, with its source.

The configuration is a tree of dataclasses loaded from YAML with Drake's
``yaml_load_typed``; ``load_config(path)`` returns the defaults overridden by
the file at ``path``.  ``validate`` refuses impossible values with a message
that names the field.

Sources used below (abbreviated in the comments):

- [Rezero] P. Fankhauser and C. Gwerder, "Modeling and Control of a Ballbot",
  ETH Zurich, 2010 (the robot "Rezero"): ball, body, wheel masses and sizes.
- [maxon-50W] maxon catalogue, EC 45 flat 43.5 mm brushless 50 W, 24 V winding:
  no-load speed 6250 rpm, stall torque 918 mNm, nominal current 2.52 A, torque
  constant 36 mNm/A, rotor inertia 135 g cm^2.
- [maxon-GP42C] maxon catalogue, planetary gearhead GP 42 C, 2-stage 15:1,
  maximum efficiency 81 %, max. continuous output torque 7.5 Nm.  Rezero used
  a maxon brushless motor with a 42 mm planetary gearhead (Drives and
  Controls, 2012); the 15:1 stage gives about Rezero's top speed (3.6 m/s).
- [paper] Zhou et al., "Learning Ball-balancing Robot Through Deep
  Reinforcement Learning" (the paper this project reproduces).
- [assumption] our own choice where no published figure was at hand; the
  reason is given beside the number.
"""

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed

from .symmetry import is_wedge_centre, three_wheels_120_apart, wedge_centres_deg
from .typed_yaml import ConfigError, check_tree, short_error

__all__ = ["Config", "ConfigError", "dump_config", "load_config", "validate"]


@dataclass
class RobotParams:
    """Masses, inertias and dimensions: Rezero (ETH) unless noted."""

    # The ball.
    ball_radius: float = 0.125  # m [Rezero]
    ball_mass: float = 2.29  # kg [Rezero]
    ball_inertia: float = 0.0239  # kg m^2 about any axis [Rezero] (a shell)

    # Everything above the ball (body, three motors, gears, omniwheels): the
    # planar model's m_B and l.
    mass_above_ball: float = 12.2  # kg [Rezero]: body 9.2 + wheels 3.0
    com_height: float = 0.339  # m above the ball centre [Rezero]
    # The body (everything above the ball except the spinning omniwheels) is
    # given the inertia of a uniform solid cylinder of this size about its own
    # centre of mass [assumption: Rezero's inertia tensor is not in our
    # references; a 0.7 m column of 0.12 m radius is Rezero's outline].
    body_inertia_radius: float = 0.12  # m [assumption]
    body_inertia_height: float = 0.70  # m [assumption]

    # Omniwheels.
    wheel_radius: float = 0.06  # m [Rezero]
    wheel_zenith_deg: float = 45.0  # contact point from the ball's top [Rezero]
    wheel_azimuths_deg: list[float] = field(
        default_factory=lambda: [90.0, 210.0, 330.0]
    )  # [paper]: wheel directions on its polar figures
    # Rotating part of one omniwheel (hub plus rollers); the rest of Rezero's
    # 1 kg wheel unit (motor, gear) is part of the body [assumption: a 120 mm
    # aluminium double omniwheel weighs about 0.3 kg].
    omniwheel_mass: float = 0.30  # kg [assumption]
    roller_rows: int = 2  # [assumption] a double-row omniwheel
    rollers_per_row: int = 3  # [assumption] see docs/model.md
    roller_row_offset: float = 0.009  # m, each row from the wheel plane
    roller_mass: float = 0.012  # kg each [assumption: rubber-coated roller]
    # Fraction of the angular pitch of one row that a roller covers; the other
    # row closes the gaps, so anything above 0.5 rolls without a gap.
    roller_coverage: float = 0.8  # [assumption]
    roller_radius: float = 0.012  # m at the roller's middle [assumption]
    # Each roller's contact surface is the sphere that osculates the wheel's
    # rim at the roller: centred on the roller's spin axis, this far from
    # the hub centre (see docs/model.md); smaller is smoother.
    roller_contact_offset: float = 0.002  # m [our modelling choice]


@dataclass
class ContactParams:
    """Time step, contact model and surface properties."""

    time_step: float = 0.002  # s; converged at the recovery edge: docs/time_step.md
    discrete_contact_approximation: str = "similar"  # docs/time_step.md
    # SAP's near-rigid regime (Drake's default 1.0); see docs/time_step.md.
    sap_near_rigid_threshold: float = 1.0
    # Ball-floor: a compliant hydroelastic ball on a rigid floor.
    ball_hydroelastic_modulus: float = 2.0e7  # Pa [assumption] ~1.5 mm sink
    ball_resolution_hint: float = 0.01  # m, tetrahedral mesh of the ball
    # The ball-floor contact (docs/time_step.md measures the three):
    # "compliant_ball": hydroelastic, the pressure field in the ball's
    # tetrahedral mesh; "compliant_floor": hydroelastic, a soft half space
    # (slab as thick as the ball's radius: the same pressure law) under a
    # rigid ball (a triangle surface mesh); "point": point contact.
    ball_floor_contact: str = "compliant_ball"
    # Turn the ball's mesh so that its (1, 1, 1) axis points up: Drake's
    # sphere meshes have a cube's symmetry, which then includes the robot's
    # 120-degree turns, so the model is exactly three-fold symmetric.
    ball_mesh_diagonal_up: bool = True
    # The compliant ball's tetrahedral mesh ("compliant_ball" only):
    # "drake", Drake's sphere mesh, refined from an octahedron to
    # ball_resolution_hint and turned by ball_mesh_diagonal_up; "icosphere",
    # the project's geodesic mesh (ball_mesh.py): each of an icosahedron's
    # 20 faces cut into ball_icosphere_frequency^2 triangles, fanned to the
    # centre, oriented for the robot's symmetry (docs/time_step.md#the-balls-mesh).
    ball_mesh: str = "drake"
    ball_icosphere_frequency: int = 14  # 3920 triangles: docs/time_step.md
    # Hunt-Crossley dissipation of every contact (ball-floor, roller-ball) [assumption:
    # a rubber that bounces little; a point contact struck at 0.1 m/s comes back at
    # 0.59 of it (0.88 with 2 s/m), at 0.3 m/s at 0.31].  10 rather than a bouncier 2:
    # with 2 the recovery edge moved with the plant step (docs/time_step.md).
    hunt_crossley_dissipation: float = 10.0  # s/m
    floor_static_friction: float = 0.9  # [assumption] rubber on floor
    floor_dynamic_friction: float = 0.8  # [assumption]
    # Roller-ball: point contact against the compliant ball (docs/model.md).
    roller_static_friction: float = 0.9  # [assumption] rubber on rubber
    roller_dynamic_friction: float = 0.8  # [assumption]
    point_contact_stiffness: float = 2.0e5  # N/m, roller-ball [assumption]
    # Viscous friction of a roller's bearing [assumption: a bushing under
    # ~50 N with friction 0.1 on a 2 mm axle gives ~0.01 N m at 10 rad/s].
    # It also tames the rollers' very light spin, which otherwise makes the
    # result depend on the time step (see docs/time_step.md).
    roller_joint_damping: float = 1.0e-3  # N m s/rad


@dataclass
class MotorParams:
    """One drive: motor, gearhead and the driver's speed loop."""

    no_load_speed_rpm: float = 6250.0  # motor shaft [maxon-50W]
    stall_torque: float = 0.918  # N m, motor shaft [maxon-50W]
    torque_constant: float = 0.036  # N m/A [maxon-50W]
    rotor_inertia: float = 1.35e-5  # kg m^2 [maxon-50W]
    gear_ratio: float = 15.0  # [maxon-GP42C]
    gear_efficiency: float = 0.81  # [maxon-GP42C]
    # The driver limits the current [assumption: twice the motor's nominal
    # 2.52 A, a usual short-term overload setting].
    current_limit: float = 4.0  # A
    # Proportional speed loop at the wheel: torque = gain * speed error
    # [assumption: a 10 ms time constant on the reflected rotor inertia].
    speed_gain: float = 0.3  # N m s/rad at the wheel
    # How a saturated drive set is shared: "per_motor" clips each motor on its
    # own; "common_scale" scales all three so the torque direction is kept.
    saturation: str = "per_motor"

    @property
    def no_load_speed(self) -> float:
        """Wheel-side no-load speed in rad/s."""
        return self.no_load_speed_rpm * 2 * math.pi / 60 / self.gear_ratio

    @property
    def stall_torque_out(self) -> float:
        """Wheel-side stall torque (voltage limited), N m."""
        return self.stall_torque * self.gear_ratio * self.gear_efficiency

    @property
    def current_torque_limit(self) -> float:
        """Wheel-side torque at the driver's current limit, N m."""
        return (
            self.torque_constant
            * self.current_limit
            * self.gear_ratio
            * self.gear_efficiency
        )


@dataclass
class ControllerParams:
    """LQR weights on the planar state [theta, phi, theta_dot, phi_dot]."""

    # theta: ball angle (ball position / R); phi: body relative to ball.
    q_diag: list[float] = field(default_factory=lambda: [0.5, 80.0, 0.5, 3.0])
    r: float = 1.0  # weight on the virtual-wheel target speed (rad/s)^2
    # Balance loop period: LQR and policy are zero-order held at this rate.
    period: float = 0.01  # s (100 Hz) [assumption: Rezero ran at 160 Hz]
    # The residual (the RL action, or the trained policy) is held this long:
    # one gym step.
    residual_period: float = 0.02  # s (50 Hz) [assumption]
    # Below this inclination the residual fades out, (beta / gate)^2, so the
    # compound controller rests like the LQR (control/residual_gate.py); 0:
    # off, the paper's compound controller [ours: how the gate was chosen,
    # docs/results.md].
    residual_gate_deg: float = 2.0  # deg
    # Weight of the tilt rate in the gate, beta^2 + (T beta')^2 [ours: 0, the
    # tilt alone; > 0 keeps the residual on while the body swings fast].
    residual_gate_rate_s: float = 0.0  # s
    # The policy learns in one canonical wedge (symmetry.py): the
    # gym env moves its observation by the robot's symmetry into the
    # 60-degree wedge centred here (deg: 0, 60, ..., 300 for the default
    # wheels) and its action back, so the compound controller has the
    # robot's symmetry exactly.  None: the robot's frame (the paper).  A
    # trained policy acts in the frame its file records (policy.py).
    # [ours: one wedge against the robot's frame, docs/results.md]
    residual_wedge_deg: float | None = 120.0
    # Within this angle of the wedge's edges (the mirror lines), the
    # diagram's residual is blended with its mirror image, so that it is
    # continuous across them (symmetry.py); 0: the network's action
    # as it is, which jumps there.  Applied where the policy runs in the
    # diagram (PolicySystem); in training the gym env's agent holds the actor,
    # and blends only with ``ddpg.wedge_blend`` (training/configs/paper.yaml
    # sets it, so the shipped policy learned through the blend it acts with).
    # [ours: why, docs/results.md]
    residual_wedge_blend_deg: float = 5.0
    # What the residual is added to: "lqr" (the paper's compound controller),
    # "lqr_free" (the LQR with the ball's position free: about the anchor
    # nearest the ball, so it holds the ball where it is rather than pulling
    # it back to the origin; controllers/lqr.py), or "library" (the library
    # controller's command, controllers/library.py: a residual learned on top
    # of the bound's tracked plans).
    residual_base: str = "lqr"
    # Viscous damping of the planar model [assumption: small, identified
    # from the 3-D plant's rolling resistance; see tests].
    mu_theta: float = 0.05  # N m s/rad, ball-floor
    mu_phi: float = 0.05  # N m s/rad, ball-body


@dataclass
class MpcParams:
    """The constrained MPC (control/mpc.py), ``--controller mpc``."""

    # Prediction: horizon_steps steps of step_s [ours: 0.4 s, about twice the
    # time constant of the upright's unstable pole (1/4.5 s) and longer than
    # a saturated push at the edge; docs/controller.md has the study].
    horizon_steps: int = 20
    step_s: float = 0.02  # s [ours: twice the balance period; 0.01 s costs 3x per solve]
    # Weights on [theta, phi, theta', phi'] and the command [ours: the LQR's,
    # so that the MPC is the LQR wherever no limit is active].
    q_diag: list[float] = field(default_factory=lambda: [0.5, 80.0, 0.5, 3.0])
    r: float = 1.0
    # "osqp" (an active-set-accurate ADMM QP solver, warm-started),
    # "clarabel" or "scs" (interior-point / conic; slower, for checks).
    solver: str = "osqp"
    # Fraction of the drives' band and current limit the plan may use
    # [ours: 1, the drives' own limits].
    limit_margin: float = 1.0


@dataclass
class TruthParams:
    """The simulated robot where it differs from the model the controllers
    were designed on.  The LQR, the MPC, the planar model and the policy's
    observation scaling read the nominal sections above; the plant, the
    drives and the sensors read these on top (``truth_config``).  Factors
    multiply the nominal value (1 = as modelled)."""

    body_mass: float = 1.0  # robot.mass_above_ball
    com_height: float = 1.0  # robot.com_height
    ball_mass: float = 1.0  # robot.ball_mass and ball_inertia (the same shell)
    body_inertia: float = 1.0  # the body's inertia (its cylinder's size by sqrt)
    ball_radius: float = 1.0  # robot.ball_radius
    floor_friction: float = 1.0  # contact.floor_static/dynamic_friction
    roller_friction: float = 1.0  # contact.roller_static/dynamic_friction
    torque_constant: float = 1.0  # motor.torque_constant (torque per ampere)
    current_limit: float = 1.0  # motor.current_limit
    # Sensor noise on what the estimator reports, Gaussian, drawn each
    # balance period from noise_seed (sigma; 0 = none).
    tilt_noise_deg: float = 0.0  # on each tilt component
    rate_noise_deg_s: float = 0.0  # on each tilt rate
    velocity_noise: float = 0.0  # m/s, on the ball velocity
    wheel_speed_noise: float = 0.0  # rad/s, on each measured wheel speed
    noise_seed: int = 0
    # Extra loop delay: the drives get their targets this many plant steps late.
    delay_steps: int = 0
    # A push: an impulse on the body (N s, horizontal, toward push_direction_deg
    # from +x), spread over push_duration_s from push_time_s (no push if 0).
    push_impulse: float = 0.0  # N s
    push_direction_deg: float = 0.0
    push_along_alpha: bool = False  # push toward each episode's alpha instead
    push_time_s: float = 1.0
    push_duration_s: float = 0.02


_TRUTH_FACTORS = ("body_mass", "com_height", "ball_mass", "body_inertia", "ball_radius",
                  "floor_friction", "roller_friction", "torque_constant", "current_limit")


@dataclass
class EpisodeParams:
    """A recovery episode and how its outcome is judged."""

    duration: float = 5.0  # s
    fall_angle_deg: float = 35.0  # beta above this: fell
    # The body origin is the ball centre; farther apart than this, the ball
    # has left the wheels: fell.
    ball_offset_limit: float = 0.03  # m
    recovered_angle_deg: float = 3.0  # beta at the end below this: recovered
    settle_angle_deg: float = 2.0  # time to settle: beta stays below this
    settle_time: float = 0.5  # s, before a settled state is sampled
    # Maps and robustness runs stop a recovered episode once the state is
    # inside this region of attraction of the LQR, well within the certified
    # one: the sublevel set of its cost-to-go whose largest inclination is
    # this (ballbot_drake/settled.py); 0: every episode runs its full duration.
    settled_tilt_deg: float = 4.0  # deg


@dataclass
class GymParams:
    """The recovery task as a gym environment (BallbotRecovery-v0)."""

    reward_constant: float = 0.7  # r = -|beta| + c, beta in rad [paper]
    # Residual virtual-wheel target speed per unit of action, rad/s.  The
    # paper sets the action's amplitude to "approximately the max speed that
    # the motor will reach" in the task: LQR recoveries at the edge of the
    # LQR's area (11 deg) reach 14-18 rad/s at the motors, 19-24 rad/s in
    # virtual-wheel terms (docs/gym.md).
    action_amplitude: float = 20.0
    # Initial tilt at reset: alpha uniform in [0, 360), beta uniform in
    # [min, max] degrees [assumption: around the LQR's recovery edge].
    reset_beta_min_deg: float = 4.0
    reset_beta_max_deg: float = 18.0
    # The fixed evaluation set: every alpha with every beta, in degrees.
    eval_alphas_deg: list[float] = field(
        default_factory=lambda: [float(a) for a in range(0, 360, 30)])
    eval_betas_deg: list[float] = field(default_factory=lambda: [8.0, 11.0, 13.0, 15.0])


@dataclass
class Config:
    robot: RobotParams = field(default_factory=RobotParams)
    contact: ContactParams = field(default_factory=ContactParams)
    motor: MotorParams = field(default_factory=MotorParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    mpc: MpcParams = field(default_factory=MpcParams)
    truth: TruthParams = field(default_factory=TruthParams)
    episode: EpisodeParams = field(default_factory=EpisodeParams)
    gym: GymParams = field(default_factory=GymParams)


_APPROXIMATIONS = ("tamsi", "sap", "similar", "lagged")
_BALL_FLOOR = ("compliant_ball", "compliant_floor", "point")
_BALL_MESHES = ("drake", "icosphere")
_RESIDUAL_BASES = ("lqr", "lqr_free", "library")
_SATURATIONS = ("per_motor", "common_scale")
_MPC_SOLVERS = ("osqp", "clarabel", "scs")


def _require(ok: bool, name: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"config field '{name}' {message}")


def _positive(value, name: str) -> None:
    _require(
        isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
        name,
        f"must be a positive finite number, got {value!r}",
    )


def _nonnegative(value, name: str) -> None:
    _require(
        isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
        name,
        f"must be a non-negative finite number, got {value!r}",
    )


def _check_wedge(azimuths, centre) -> None:
    _require(three_wheels_120_apart(azimuths),
             "controller.residual_wedge_deg",
             f"needs three wheels 120 deg apart, got {list(azimuths)}")
    centres = wedge_centres_deg(azimuths)
    _require(isinstance(centre, (int, float)) and math.isfinite(centre)
             and is_wedge_centre(azimuths, centre),
             "controller.residual_wedge_deg",
             f"must be one of {', '.join(f'{c:g}' for c in centres)} (a wedge's centre, "
             f"halfway between the wheels' mirror lines) or null, got {centre!r}")


def validate(config: Config) -> Config:
    """Raises ConfigError naming the first impossible field; returns config."""
    r, c, m, k, e, g = (
        config.robot,
        config.contact,
        config.motor,
        config.controller,
        config.episode,
        config.gym,
    )
    for section, obj in (
        ("robot", r),
        ("contact", c),
        ("motor", m),
        ("controller", k),
        ("mpc", config.mpc),
        ("truth", config.truth),
        ("episode", e),
        ("gym", g),
    ):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            name = f"{section}.{f.name}"
            if isinstance(value, bool):
                continue
            if isinstance(value, float):
                _require(math.isfinite(value), name, f"must be finite, got {value}")
    positive = {
        "robot": [
            "ball_radius", "ball_mass", "ball_inertia", "mass_above_ball",
            "com_height", "body_inertia_radius", "body_inertia_height",
            "wheel_radius", "omniwheel_mass", "roller_mass", "roller_radius",
        ],
        "contact": [
            "time_step", "ball_hydroelastic_modulus", "ball_resolution_hint",
            "floor_static_friction", "floor_dynamic_friction",
            "roller_static_friction", "roller_dynamic_friction",
            "point_contact_stiffness",
        ],
        "motor": [
            "no_load_speed_rpm", "stall_torque", "torque_constant",
            "rotor_inertia", "gear_ratio", "gear_efficiency", "current_limit",
            "speed_gain",
        ],
        "controller": ["r", "period", "residual_period"],
        "episode": [
            "duration", "fall_angle_deg", "ball_offset_limit",
            "recovered_angle_deg", "settle_angle_deg",
        ],
    }
    for section, names in positive.items():
        obj = getattr(config, section)
        for name in names:
            _positive(getattr(obj, name), f"{section}.{name}")
    for name in ("hunt_crossley_dissipation", "roller_joint_damping"):
        _nonnegative(getattr(c, name), f"contact.{name}")
    for name in ("mu_theta", "mu_phi"):
        _nonnegative(getattr(k, name), f"controller.{name}")
    _nonnegative(e.settle_time, "episode.settle_time")

    _require(0 < r.wheel_zenith_deg < 90, "robot.wheel_zenith_deg",
             f"must lie in (0, 90), got {r.wheel_zenith_deg}")
    _require(len(r.wheel_azimuths_deg) == 3, "robot.wheel_azimuths_deg",
             f"must list three azimuths, got {r.wheel_azimuths_deg}")
    if k.residual_wedge_deg is not None:
        _check_wedge(r.wheel_azimuths_deg, k.residual_wedge_deg)
    _require(r.roller_rows in (2, 3, 4), "robot.roller_rows",
             f"must be 2, 3 or 4, got {r.roller_rows}")
    _require(isinstance(r.rollers_per_row, int) and 3 <= r.rollers_per_row <= 16,
             "robot.rollers_per_row",
             f"must be an integer in [3, 16], got {r.rollers_per_row}")
    _require(0.5 < r.roller_coverage < 1.0, "robot.roller_coverage",
             f"must lie in (0.5, 1), got {r.roller_coverage}")
    _require(r.ball_inertia <= r.ball_mass * r.ball_radius**2 * (2 / 3) * 1.01,
             "robot.ball_inertia",
             "exceeds that of a thin shell (2/3 m R^2): impossible")
    _require(r.roller_radius < r.wheel_radius / 2, "robot.roller_radius",
             f"must be below half the wheel radius, got {r.roller_radius}")
    _require(0 < r.roller_contact_offset < r.wheel_radius - r.roller_radius,
             "robot.roller_contact_offset",
             "must lie between 0 and the roller axle's distance from the hub "
             f"({r.wheel_radius - r.roller_radius:g} m), got {r.roller_contact_offset}")
    _require(0 <= r.roller_row_offset < r.wheel_radius, "robot.roller_row_offset",
             f"must lie in [0, wheel_radius), got {r.roller_row_offset}")
    rolling_mass = 3 * r.omniwheel_mass
    _require(rolling_mass < r.mass_above_ball, "robot.omniwheel_mass",
             "three omniwheels outweigh the whole robot above the ball")
    _require(r.roller_rows * r.rollers_per_row * r.roller_mass < r.omniwheel_mass,
             "robot.roller_mass", "the rollers outweigh their omniwheel")
    _require(c.floor_dynamic_friction <= c.floor_static_friction,
             "contact.floor_dynamic_friction", "must not exceed static friction")
    _require(c.roller_dynamic_friction <= c.roller_static_friction,
             "contact.roller_dynamic_friction", "must not exceed static friction")
    _require(c.discrete_contact_approximation in _APPROXIMATIONS,
             "contact.discrete_contact_approximation",
             f"must be one of {_APPROXIMATIONS}, got "
             f"{c.discrete_contact_approximation!r}")
    _require(c.ball_floor_contact in _BALL_FLOOR, "contact.ball_floor_contact",
             f"must be one of {_BALL_FLOOR}, got {c.ball_floor_contact!r}")
    _require(c.ball_mesh in _BALL_MESHES, "contact.ball_mesh",
             f"must be one of {_BALL_MESHES}, got {c.ball_mesh!r}")
    _require(isinstance(c.ball_icosphere_frequency, int)
             and not isinstance(c.ball_icosphere_frequency, bool)
             and 1 <= c.ball_icosphere_frequency <= 64,
             "contact.ball_icosphere_frequency",
             f"must be an integer in [1, 64], got {c.ball_icosphere_frequency!r}")
    _require(0 <= k.residual_gate_deg < 45, "controller.residual_gate_deg",
             f"must lie in [0, 45) degrees, got {k.residual_gate_deg}")
    _require(k.residual_base in _RESIDUAL_BASES, "controller.residual_base",
             f"must be one of {_RESIDUAL_BASES}, got {k.residual_base!r}")
    t = config.truth
    for name in _TRUTH_FACTORS:
        value = getattr(t, name)
        _require(0 < value <= 10, f"truth.{name}", f"must be a factor in (0, 10], got {value}")
    for name in ("tilt_noise_deg", "rate_noise_deg_s", "velocity_noise", "wheel_speed_noise",
                 "push_impulse", "push_time_s", "push_duration_s"):
        _nonnegative(getattr(t, name), f"truth.{name}")
    _require(0 <= t.delay_steps <= 1000, "truth.delay_steps",
             f"must lie in [0, 1000] plant steps, got {t.delay_steps}")
    _require(t.push_duration_s > 0, "truth.push_duration_s", "must be positive")
    # Drake's pair rule 2ab/(a+b), with the ball given the rollers' friction
    # (model.py): a floor friction needs a ball friction above half of it.
    for kind in ("static", "dynamic"):
        floor = getattr(c, f"floor_{kind}_friction") * t.floor_friction
        roller = getattr(c, f"roller_{kind}_friction") * t.roller_friction
        _require(2 * roller > floor, "truth.roller_friction",
                 f"the simulated rollers' {kind} friction ({roller:g}) must exceed half the "
                 f"floor's ({floor:g}): Drake combines frictions as 2ab/(a+b)")
    mp = config.mpc
    _require(1 <= mp.horizon_steps <= 500, "mpc.horizon_steps",
             f"must lie in [1, 500], got {mp.horizon_steps}")
    _require(mp.step_s > 0, "mpc.step_s", f"must be positive, got {mp.step_s}")
    _require(len(mp.q_diag) == 4 and all(q >= 0 for q in mp.q_diag), "mpc.q_diag",
             f"must be 4 non-negative weights, got {mp.q_diag}")
    _require(mp.r > 0, "mpc.r", f"must be positive, got {mp.r}")
    _require(mp.solver in _MPC_SOLVERS, "mpc.solver",
             f"must be one of {_MPC_SOLVERS}, got {mp.solver!r}")
    _require(0 < mp.limit_margin <= 1, "mpc.limit_margin",
             f"must lie in (0, 1], got {mp.limit_margin}")
    _require(0 <= k.residual_wedge_blend_deg <= 30, "controller.residual_wedge_blend_deg",
             f"must lie in [0, 30] degrees (half a wedge), got {k.residual_wedge_blend_deg}")
    _require(0 <= k.residual_gate_rate_s <= 10, "controller.residual_gate_rate_s",
             f"must lie in [0, 10] s, got {k.residual_gate_rate_s}")
    _require(c.time_step <= 0.02, "contact.time_step",
             f"must be at most 0.02 s, got {c.time_step}")
    _require(m.gear_efficiency <= 1, "motor.gear_efficiency",
             f"must be at most 1, got {m.gear_efficiency}")
    _require(m.saturation in _SATURATIONS, "motor.saturation",
             f"must be one of {_SATURATIONS}, got {m.saturation!r}")
    _require(len(k.q_diag) == 4 and all(q >= 0 for q in k.q_diag),
             "controller.q_diag", f"must be 4 non-negative weights, got {k.q_diag}")
    ratio = k.period / c.time_step
    _require(abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
             "controller.period",
             f"must be a whole multiple of contact.time_step ({c.time_step}), "
             f"got {k.period}")
    ratio = k.residual_period / c.time_step
    _require(abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
             "controller.residual_period",
             f"must be a whole multiple of contact.time_step ({c.time_step}), "
             f"got {k.residual_period}")
    _require(e.fall_angle_deg < 90, "episode.fall_angle_deg",
             f"must be below 90, got {e.fall_angle_deg}")
    _require(e.recovered_angle_deg < e.fall_angle_deg, "episode.recovered_angle_deg",
             "must be below episode.fall_angle_deg")
    ratio = e.duration / k.residual_period
    _require(abs(ratio - round(ratio)) < 1e-6, "episode.duration",
             f"must be a whole number of residual periods ({k.residual_period} s)")
    _positive(g.action_amplitude, "gym.action_amplitude")
    _require(0 <= g.reset_beta_min_deg <= g.reset_beta_max_deg <= 60,
             "gym.reset_beta_max_deg",
             "needs 0 <= gym.reset_beta_min_deg <= gym.reset_beta_max_deg <= 60")
    _require(len(g.eval_alphas_deg) > 0 and len(g.eval_betas_deg) > 0, "gym.eval_betas_deg",
             "the evaluation set needs at least one alpha and one beta")
    _require(all(0 <= b <= 60 for b in g.eval_betas_deg), "gym.eval_betas_deg",
             f"must lie in [0, 60], got {g.eval_betas_deg}")
    _require(all(math.isfinite(a) for a in g.eval_alphas_deg), "gym.eval_alphas_deg",
             f"must be finite, got {g.eval_alphas_deg}")
    return config


def truth_config(config: Config) -> Config:
    """The configuration of the simulated robot: the nominal one with the
    ``truth`` factors applied (the same object when every factor is 1)."""
    t = config.truth
    if all(getattr(t, name) == 1.0 for name in _TRUTH_FACTORS):
        return config
    out = copy.deepcopy(config)
    r, c, m = out.robot, out.contact, out.motor
    r.mass_above_ball *= t.body_mass
    r.com_height *= t.com_height
    r.ball_mass *= t.ball_mass
    r.ball_inertia *= t.ball_mass * t.ball_radius ** 2
    r.ball_radius *= t.ball_radius
    scale = math.sqrt(t.body_inertia)
    r.body_inertia_radius *= scale
    r.body_inertia_height *= scale
    c.floor_static_friction *= t.floor_friction
    c.floor_dynamic_friction *= t.floor_friction
    c.roller_static_friction *= t.roller_friction
    c.roller_dynamic_friction *= t.roller_friction
    m.torque_constant *= t.torque_constant
    m.current_limit *= t.current_limit
    return out


def load_config(path: str | Path | None = None) -> Config:
    """The default configuration, or the defaults overridden by a YAML file.

    Raises ConfigError (a ValueError) for a missing file, an unknown field,
    a wrong type or an impossible value; the message names the field.
    """
    config = Config()
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"config file not found: {path}")
        try:
            raw = yaml_load(filename=str(path))
        except Exception as err:  # a YAML syntax error
            raise ConfigError(f"{path}: not valid YAML: {short_error(err)}") from None
        if raw is not None:
            try:
                check_tree(raw, Config)
            except ConfigError as err:
                raise ConfigError(f"{path}: {err}") from None
        try:
            config = yaml_load_typed(
                schema=Config, filename=str(path), defaults=Config()
            )
        except (RuntimeError, TypeError, ValueError, KeyError) as err:
            raise ConfigError(f"{path}: {short_error(err)}") from None
        try:
            return validate(config)
        except ConfigError as err:  # a value out of range: say in which file
            raise ConfigError(f"{path}: {err}") from None
    return validate(config)


def dump_config(config: Config) -> str:
    """The configuration as YAML (round-trips through load_config)."""
    return yaml_dump_typed(config)


def config_to_dict(config: Config) -> dict:
    return dataclasses.asdict(config)
