"""Generates the robot description, models/ballbot.sdf, from the parameters.

The committed models/ballbot.sdf is the output for the default parameters
(``python -m ballbot_drake.sdf`` rewrites it; a test checks it is current).
A configuration with other robot, contact or motor parameters gets its own
SDF string from ``make_sdf``.

Geometry (body frame B: origin at the ball centre, z along the body axis):

- wheel i touches the ball at n_i = (sin z cos a_i, sin z sin a_i, cos z), z
  the zenith angle of the contact (45 deg) and a_i the wheel azimuth;
- its axle is the meridian tangent a_i = (-cos z cos a_i, -cos z sin a_i,
  sin z): the wheel plane holds n_i, the azimuthal tangent and the ball
  centre, so the wheel drives the ball along the azimuthal tangent and its
  rollers let the ball slide freely along the axle;
- each omniwheel is a hub (the only actuated joints) carrying ``roller_rows``
  rows of ``rollers_per_row`` passive rollers, the rows ``roller_row_offset``
  to either side of the wheel plane and staggered by a fraction of a pitch.

The rollers' contact model (see docs/model.md): a roller k at angle
g_k on its hub spins about the tangent t_k.  Its contact surface is the
sphere of radius r_w - e centred on the hub's radius at angle g_k, a
distance e (``roller_contact_offset``) from the hub centre, and the roller's
spin axis is the tangent through that centre.  So (1) the sphere touches the
ball exactly where the wheel's rim does when the roller faces the ball, (2)
the rim radius seen by the ball stays within e (1 + e / (r_w - e)) p^2 / 2 of
r_w, p the half-pitch between rollers (0.28 mm by default), (3) spinning the
roller moves its surface along the axle, the omniwheel's free direction, and
does not change its geometry, and (4) sphere-sphere contact is exact and
cheap in Drake.  The roller's visual barrel is drawn on the hub where the
real roller sits.
"""

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

from .params import Config, load_config
from .paths import MODELS_DIR

SDF_PATH = MODELS_DIR / "ballbot.sdf"


@dataclass(frozen=True)
class WheelGeometry:
    """Where one omniwheel sits, in the body frame B."""

    index: int
    azimuth: float  # rad
    contact_dir: np.ndarray  # n_i, unit
    axle: np.ndarray  # a_i, unit, the hub joint's positive axis
    center: np.ndarray  # hub centre, m


def contact_sphere_radius(robot) -> float:
    return robot.wheel_radius - robot.roller_contact_offset


def hub_distance(robot) -> float:
    """Ball centre to hub centre, so that the rollers just touch the ball.

    A roller sphere (radius r_w - e) centred e from the hub centre and w off
    the wheel plane touches the ball (radius R) facing it when
    (D - e)^2 + w^2 = (R + r_w - e)^2.
    """
    e, w = robot.roller_contact_offset, robot.roller_row_offset
    reach = robot.ball_radius + contact_sphere_radius(robot)
    return e + math.sqrt(reach**2 - w**2)


def wheel_geometry(robot) -> list[WheelGeometry]:
    zen = math.radians(robot.wheel_zenith_deg)
    distance = hub_distance(robot)
    wheels = []
    for i, az_deg in enumerate(robot.wheel_azimuths_deg):
        az = math.radians(az_deg)
        n = np.array([math.sin(zen) * math.cos(az), math.sin(zen) * math.sin(az),
                      math.cos(zen)])
        a = np.array([-math.cos(zen) * math.cos(az), -math.cos(zen) * math.sin(az),
                      math.sin(zen)])
        wheels.append(WheelGeometry(i, az, n, a, distance * n))
    return wheels


def hub_rotation(wheel: WheelGeometry) -> np.ndarray:
    """R_BH: hub frame x toward the ball contact, z along the axle."""
    x = -wheel.contact_dir
    z = wheel.axle
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


@dataclass(frozen=True)
class RollerLayout:
    row: int
    k: int
    angle: float  # rad, position on the hub, from the hub's x axis
    axial: float  # m along the hub axis


def roller_layout(robot) -> list[RollerLayout]:
    n, rows = robot.rollers_per_row, robot.roller_rows
    offsets = _row_offsets(robot)
    rollers = []
    for row, axial in enumerate(offsets):
        for k in range(n):
            angle = 2 * math.pi * (k + row / rows) / n
            rollers.append(RollerLayout(row, k, angle, axial))
    return rollers


def _row_offsets(robot) -> list[float]:
    w = robot.roller_row_offset
    if robot.roller_rows == 2:
        return [w, -w]
    return list(np.linspace(w, -w, robot.roller_rows))


def roller_half_length(robot) -> float:
    """Half a (visual) roller's length: it spans coverage * pitch of its row."""
    half_angle = robot.roller_coverage * math.pi / robot.rollers_per_row
    return robot.wheel_radius * math.sin(half_angle)


def rim_radius_variation(robot) -> float:
    """Largest drop of the rolling radius between two rollers, in m."""
    e = robot.roller_contact_offset
    rho = contact_sphere_radius(robot)
    half_pitch = math.pi / (robot.rollers_per_row * robot.roller_rows)
    # Outermost point of the sphere at angle p off its centre direction.
    reach = e * math.cos(half_pitch) + math.sqrt(rho**2 - (e * math.sin(half_pitch))**2)
    return robot.wheel_radius - reach


@dataclass(frozen=True)
class MassProperties:
    """Masses and inertias the SDF gives each link."""

    body_mass: float
    body_com_height: float
    body_inertia: tuple[float, float, float]  # about the body's own COM
    hub_mass: float
    hub_inertia: tuple[float, float, float]  # about the hub centre, hub frame
    roller_inertia: tuple[float, float, float]  # roller frame (z: spin axis)


def mass_properties(robot) -> MassProperties:
    wheels = wheel_geometry(robot)
    n_rollers = robot.roller_rows * robot.rollers_per_row
    wheel_height = float(wheels[0].center[2])
    wheel_total = 3 * robot.omniwheel_mass
    body_mass = robot.mass_above_ball - wheel_total
    # The omniwheels' centres of mass are their hub centres, so the body's
    # own COM is placed to put the whole assembly's COM at com_height.
    body_com = (robot.mass_above_ball * robot.com_height
                - wheel_total * wheel_height) / body_mass
    r, h = robot.body_inertia_radius, robot.body_inertia_height
    ixx = body_mass * (3 * r**2 + h**2) / 12
    izz = body_mass * r**2 / 2
    # A real roller: a solid cylinder of its middle radius and its length,
    # spinning about an axle d_real = r_w - r_roller from the hub axis.
    rr = robot.roller_radius
    length = 2 * roller_half_length(robot)
    m_r = robot.roller_mass
    spin_real = 0.5 * m_r * rr**2
    trans_real = m_r * (3 * rr**2 + length**2) / 12
    # Our roller body spins about an axle e from the hub axis and meets the
    # ball at the contact sphere's radius rho_c, not at rr.  Its spin inertia
    # is scaled by (rho_c / rr)^2 so that the ball, sliding along the axle,
    # meets the real roller's lateral inertia (m_r / 2); its transverse
    # inertia is raised to keep the tensor physical (I_t >= I_s / 2).
    rho_c = contact_sphere_radius(robot)
    spin = spin_real * (rho_c / rr) ** 2
    trans = max(trans_real, 0.5 * spin + 1e-9)
    # Hub: a disc of 0.7 wheel radii, plus what makes the omniwheel's
    # inertia about (and across) its axle that of the real wheel, whose
    # rollers sit at d_real: the roller bodies bring m_r e^2 + trans each.
    n = n_rollers
    hub_mass = robot.omniwheel_mass - n * m_r
    hub_r = 0.7 * robot.wheel_radius
    d_real = robot.wheel_radius - rr
    e = robot.roller_contact_offset
    w2 = sum(w * w for w in _row_offsets(robot)) * robot.rollers_per_row
    real_axial = n * (m_r * d_real**2 + trans_real)
    ours_axial = n * (m_r * e**2 + trans)
    # Across the axle (ring of rollers): half their in-plane spread plus the
    # row offsets, plus the average of each roller's own inertia.
    real_trans = n * (0.5 * m_r * d_real**2 + 0.5 * (spin_real + trans_real)) + m_r * w2
    ours_trans = n * (0.5 * m_r * e**2 + 0.5 * (spin + trans)) + m_r * w2
    hub_axial = 0.5 * hub_mass * hub_r**2 + real_axial - ours_axial
    # A rigid body needs I_axial <= 2 I_transverse: where the moved rollers
    # leave the hub short of that, its transverse inertia is raised (by
    # about 1e-4 kg m^2, beside the body's 0.5: immaterial).
    hub_trans = max(0.25 * hub_mass * hub_r**2 + real_trans - ours_trans,
                    0.5 * hub_axial + 1e-9)
    if hub_axial <= 0:
        raise ValueError("omniwheel inertia cannot be matched: lighten the rollers")
    return MassProperties(
        body_mass=body_mass,
        body_com_height=body_com,
        body_inertia=(ixx, ixx, izz),
        hub_mass=hub_mass,
        hub_inertia=(hub_trans, hub_trans, hub_axial),
        roller_inertia=(trans, trans, spin),
    )


def _fmt(v: float) -> str:
    return "0" if abs(v) < 1e-15 else f"{v:.9g}"


def _pose(p, R=None) -> str:
    """SDF pose text from a position and a rotation matrix."""
    rpy = (0.0, 0.0, 0.0) if R is None else _rpy(R)
    return " ".join(_fmt(v) for v in list(p) + list(rpy))


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    # SDF/Drake convention: R = Rz(yaw) Ry(pitch) Rx(roll).
    pitch = math.asin(-max(-1.0, min(1.0, R[2, 0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return roll, pitch, yaw


def _inertial(mass: float, diag, com=(0.0, 0.0, 0.0)) -> str:
    ixx, iyy, izz = (_fmt(v) for v in diag)
    return f"""      <inertial>
        <pose>{_pose(com)}</pose>
        <mass>{_fmt(mass)}</mass>
        <inertia>
          <ixx>{ixx}</ixx><iyy>{iyy}</iyy><izz>{izz}</izz>
          <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>
        </inertia>
      </inertial>
"""


def _visual(name: str, geometry: str, rgba, pose: str | None = None) -> str:
    color = " ".join(f"{v:g}" for v in rgba)
    pose_xml = f"\n        <pose>{pose}</pose>" if pose else ""
    return f"""      <visual name="{name}">{pose_xml}
        <geometry>{geometry}</geometry>
        <material><diffuse>{color}</diffuse></material>
      </visual>
"""


def _diagonal_up() -> np.ndarray:
    """The ball mesh's pose in the ball: its (1, 1, 1) axis up, then turned
    45 degrees about z.  Drake's sphere meshes have a cube's symmetry; so
    placed, it includes the robot's: the turns by 120 degrees about z and
    the mirrors through the planes at azimuth 30, 90 and 150 degrees, those
    of the wheels at 90, 210 and 330 (tests/test_gym_env.py)."""
    a = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)  # (1, 1, 1) x z, normalised
    t = math.acos(1.0 / math.sqrt(3.0))
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    up = np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K
    c = s = math.sqrt(0.5)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ up


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def uses_own_ball_mesh(config: Config) -> bool:
    """Whether the floor meets the project's icosphere (ball_mesh.py) rather
    than Drake's sphere mesh: the ball's SDF sphere then serves the rollers."""
    contact = config.contact
    return contact.ball_floor_contact == "compliant_ball" and contact.ball_mesh == "icosphere"


def ball_link(config: Config) -> str:
    """The ball's <link>: a free, compliant-hydroelastic sphere."""
    robot, contact = config.robot, config.contact
    R = robot.ball_radius
    k2 = _fmt(2 * contact.point_contact_stiffness)
    mu_s, mu_d = _fmt(contact.roller_static_friction), _fmt(contact.roller_dynamic_friction)
    own_mesh = uses_own_ball_mesh(config)
    if own_mesh:
        # The floor meets the project's mesh (model.py adds it); this sphere
        # is for the rollers alone, point contact as before.
        hydro = "<!-- rollers only: the floor meets the ball's icosphere (model.py) -->"
    elif contact.ball_floor_contact == "compliant_ball":
        hydro = (f"<drake:compliant_hydroelastic/>\n          <drake:hydroelastic_modulus>"
                 f"{_fmt(contact.ball_hydroelastic_modulus)}</drake:hydroelastic_modulus>")
    elif contact.ball_floor_contact == "compliant_floor":
        hydro = "<drake:rigid_hydroelastic/>"
    else:
        hydro = ""
    out = [f"""    <link name="ball">
      <pose>0 0 {_fmt(R)} 0 0 0</pose>
{_inertial(robot.ball_mass, (robot.ball_inertia,) * 3)}"""]
    out.append(_visual("ball_visual", f"<sphere><radius>{_fmt(R)}</radius></sphere>",
                       (0.85, 0.35, 0.1, 1.0)))
    # Two white bands so the ball's rolling shows in a replay.
    for j, R_band in enumerate((np.eye(3), _rot_x(math.pi / 2))):
        out.append(_visual(
            f"ball_band_{j}",
            f"<cylinder><radius>{_fmt(R * 1.004)}</radius><length>0.012</length></cylinder>",
            (0.95, 0.95, 0.9, 1.0), _pose((0, 0, 0), R_band)))
    pose = ""
    if contact.ball_mesh_diagonal_up and not own_mesh:
        pose = f"\n        <pose>{_pose((0, 0, 0), _diagonal_up())}</pose>"
    hint = ("" if own_mesh else f"<drake:mesh_resolution_hint>{_fmt(contact.ball_resolution_hint)}"
            "</drake:mesh_resolution_hint>")
    out.append(f"""      <collision name="ball_collision">{pose}
        <geometry><sphere><radius>{_fmt(R)}</radius></sphere></geometry>
        <drake:proximity_properties>
          {hydro}
          {hint}
          <drake:hunt_crossley_dissipation>{_fmt(contact.hunt_crossley_dissipation)}</drake:hunt_crossley_dissipation>
          <drake:point_contact_stiffness>{k2}</drake:point_contact_stiffness>
          <drake:mu_static>{mu_s}</drake:mu_static>
          <drake:mu_dynamic>{mu_d}</drake:mu_dynamic>
        </drake:proximity_properties>
      </collision>
    </link>
""")
    return "".join(out)


def make_ball_sdf(config: Config | None = None) -> str:
    """An SDF holding the ball alone (for checks of its contact with the floor)."""
    config = config or Config()
    return ('<?xml version="1.0"?>\n<sdf version="1.9">\n  <model name="ball_alone">\n'
            + ball_link(config) + "  </model>\n</sdf>\n")


def make_sdf(config: Config | None = None) -> str:
    """The SDF text for a configuration (robot, contact and drive data)."""
    config = config or Config()
    robot, contact, motor = config.robot, config.contact, config.motor
    mp = mass_properties(robot)
    wheels = wheel_geometry(robot)
    rollers = roller_layout(robot)
    R = robot.ball_radius
    # Drake combines two geometries' point stiffnesses in series, so ball and
    # rollers each carry twice the pair's stiffness; equal friction on both
    # gives the pair that friction (model.py sets the floor's to match).
    k2 = _fmt(2 * contact.point_contact_stiffness)
    mu_s, mu_d = _fmt(contact.roller_static_friction), _fmt(contact.roller_dynamic_friction)
    out = ["""<?xml version="1.0"?>
<!-- Generated by ballbot_drake/sdf.py from the default parameters: do not
     edit by hand; run `python -m ballbot_drake.sdf` after changing them. -->
<sdf version="1.9">
  <model name="ballbot">
""", ball_link(config)]
    # The body: a free body whose frame origin is the ball centre.
    col_bottom = float(wheels[0].center[2]) + robot.wheel_radius + 0.02
    col_top = max(2.0 * mp.body_com_height, col_bottom + 0.3)
    col_len, col_mid = col_top - col_bottom, 0.5 * (col_top + col_bottom)
    column = (f"<cylinder><radius>{_fmt(robot.body_inertia_radius)}</radius>"
              f"<length>{_fmt(col_len)}</length></cylinder>")
    out.append(f"""    <link name="body">
      <pose>0 0 {_fmt(R)} 0 0 0</pose>
{_inertial(mp.body_mass, mp.body_inertia, (0, 0, mp.body_com_height))}""")
    out.append(_visual("column", column, (0.75, 0.78, 0.82, 1.0),
                       _pose((0, 0, col_mid))))
    out.append(_visual(
        "deck",
        f"<cylinder><radius>{_fmt(R + robot.wheel_radius)}</radius><length>0.012</length></cylinder>",
        (0.3, 0.3, 0.35, 1.0), _pose((0, 0, col_bottom))))
    out.append(_visual("heading", "<box><size>0.04 0.04 0.04</size></box>",
                       (0.1, 0.6, 0.2, 1.0),
                       _pose((robot.body_inertia_radius, 0, col_top - 0.05))))
    for w in wheels:
        out.append(_visual(
            f"motor_{w.index}",
            "<cylinder><radius>0.022</radius><length>0.07</length></cylinder>",
            (0.15, 0.15, 0.18, 1.0), _pose(w.center - 0.05 * w.axle, hub_rotation(w))))
    out.append(f"""      <collision name="column_collision">
        <pose>{_pose((0, 0, col_mid))}</pose>
        <geometry>{column}</geometry>
        <drake:proximity_properties>
          <drake:mu_static>0.5</drake:mu_static>
          <drake:mu_dynamic>0.4</drake:mu_dynamic>
        </drake:proximity_properties>
      </collision>
    </link>
""")

    # The most torque a drive can ever give: its current limit (braking at
    # speed the voltage would allow up to twice the stall torque).
    effort = _fmt(min(motor.current_torque_limit, 2 * motor.stall_torque_out))
    d_real = robot.wheel_radius - robot.roller_radius
    e = robot.roller_contact_offset
    barrel = (f"<ellipsoid><radii>{_fmt(robot.roller_radius)} {_fmt(robot.roller_radius)} "
              f"{_fmt(roller_half_length(robot))}</radii></ellipsoid>")
    sphere = f"<sphere><radius>{_fmt(contact_sphere_radius(robot))}</radius></sphere>"
    hub_len = 2 * robot.roller_row_offset + 0.01
    for w in wheels:
        hub = f"wheel{w.index}_hub"
        out.append(f"""    <link name="{hub}">
      <pose relative_to="body">{_pose(w.center, hub_rotation(w))}</pose>
{_inertial(mp.hub_mass, mp.hub_inertia)}""")
        out.append(_visual(
            f"{hub}_disc",
            f"<cylinder><radius>{_fmt(0.7 * robot.wheel_radius)}</radius>"
            f"<length>{_fmt(hub_len)}</length></cylinder>",
            (0.55, 0.57, 0.6, 1.0)))
        out.append(_visual(
            f"{hub}_mark",
            f"<box><size>{_fmt(0.3 * robot.wheel_radius)} 0.01 {_fmt(hub_len + 0.004)}</size></box>",
            (0.9, 0.8, 0.1, 1.0), _pose((0.45 * robot.wheel_radius, 0, 0))))
        for r in rollers:
            radial = np.array([math.cos(r.angle), math.sin(r.angle), 0.0])
            tangent = np.array([-math.sin(r.angle), math.cos(r.angle), 0.0])
            R_HR = np.column_stack([radial, np.cross(tangent, radial), tangent])
            out.append(_visual(
                f"{hub}_barrel{r.row}_{r.k}", barrel, (0.12, 0.12, 0.12, 1.0),
                _pose(d_real * radial + [0, 0, r.axial], R_HR)))
        out.append(f"""    </link>
    <joint name="wheel{w.index}" type="revolute">
      <parent>body</parent>
      <child>{hub}</child>
      <axis>
        <xyz>0 0 1</xyz>
        <limit><effort>{effort}</effort></limit>
        <dynamics><damping>0</damping></dynamics>
      </axis>
      <drake:rotor_inertia>{_fmt(motor.rotor_inertia)}</drake:rotor_inertia>
      <drake:gear_ratio>{_fmt(motor.gear_ratio)}</drake:gear_ratio>
    </joint>
""")
        for r in rollers:
            name = f"wheel{w.index}_roller{r.row}_{r.k}"
            radial = np.array([math.cos(r.angle), math.sin(r.angle), 0.0])
            tangent = np.array([-math.sin(r.angle), math.cos(r.angle), 0.0])
            R_HR = np.column_stack([radial, np.cross(tangent, radial), tangent])
            out.append(f"""    <link name="{name}">
      <pose relative_to="{hub}">{_pose(e * radial + [0, 0, r.axial], R_HR)}</pose>
{_inertial(robot.roller_mass, mp.roller_inertia)}      <collision name="{name}_collision">
        <geometry>{sphere}</geometry>
        <drake:proximity_properties>
          <drake:point_contact_stiffness>{k2}</drake:point_contact_stiffness>
          <drake:hunt_crossley_dissipation>{_fmt(contact.hunt_crossley_dissipation)}</drake:hunt_crossley_dissipation>
          <drake:mu_static>{mu_s}</drake:mu_static>
          <drake:mu_dynamic>{mu_d}</drake:mu_dynamic>
        </drake:proximity_properties>
      </collision>
    </link>
    <joint name="{name}_axle" type="revolute">
      <parent>{hub}</parent>
      <child>{name}</child>
      <axis>
        <xyz>0 0 1</xyz>
        <limit><effort>0</effort></limit>
        <dynamics><damping>{_fmt(contact.roller_joint_damping)}</damping></dynamics>
      </axis>
    </joint>
""")
    out.append("  </model>\n</sdf>\n")
    return "".join(out)


def robot_matches_default(config: Config) -> bool:
    """True when the committed SDF describes this configuration's robot."""
    return make_sdf(config) == make_sdf(Config())


def write_default_model(path=SDF_PATH) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(make_sdf(Config()))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m ballbot_drake.sdf",
        description="Regenerate models/ballbot.sdf from the default parameters, "
        "or print the SDF that a config file describes.",
    )
    parser.add_argument("--config", help="print the SDF for this YAML config instead")
    args = parser.parse_args(argv)
    if args.config:
        sys.stdout.write(make_sdf(load_config(args.config)))
        return 0
    write_default_model()
    print(f"wrote {SDF_PATH}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
