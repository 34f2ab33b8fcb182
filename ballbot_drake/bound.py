"""The physical limit of recovery: the largest tilt any controller could undo.

For a direction alpha, ``beta_bound`` searches the initial tilt beta (a
scan, then a refinement above the largest success); each step asks
trajectory optimisation (Drake's ``DirectCollocation`` on the
paper's planar model, solved by SNOPT or IPOPT) whether some torque history
takes the robot from beta at rest to upright at rest, under

- the drives' limits: the three motor torques within the DC torque-speed
  band and the driver's current limit at the wheel speeds of the motion;
- the wheel-ball traction of the three contacts in their 3-D places: each
  wheel's normal force at least zero (it stays on the ball) and its drive
  force inside the friction cone, |F_i| <= mu_roller N_i;
- the ball-floor contact: vertical force at least zero, horizontal force
  inside the floor's friction cone.

The motion is kept in the vertical plane of alpha (the body tilts about
e_p = z x (cos alpha, sin alpha, 0), the ball rolls along alpha); the three
drive forces then follow from the planar torque tau (they must give the
torque -tau e_p on the ball and nothing about the other two axes), the
normal forces from the body's acceleration (its Newton equation), so every
constraint is a function of the collocation state and input.

What makes it an upper bound, and what does not (docs/results.md):
- relaxations (the bound may be higher than any controller reaches): the
  drives may add a torque about the body's axis (the ball spins about it,
  the body counter-spins; nothing in the plane changes) to share the
  traction among the wheels; torque is commanded directly, not through the
  drives' speed loop; the whole
  torque history is known in advance (no feedback delay, no estimator, no
  sampling); static friction coefficients; massless wheels and rollers;
  rigid contacts (no compliance, no wheel bouncing);
- restrictions (the bound may be lower than the true limit): the motion stays
  in the plane of alpha (no yaw, no sideways excursion), the ball rolls
  without slipping on the floor, and a local solver's "infeasible" is not a
  proof; the search keeps the largest beta the solver could reach.
"""

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import cos, sin
from pydrake.planning import DirectCollocation
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions
from pydrake.trajectories import PiecewisePolynomial
from tqdm import tqdm

from .control.kinematics import virtual_from_motor
from .control.lqr import design_lqr
from .controllers.tracker import Tracker
from .params import Config
from .planar import PlanarBallbot_, accelerations, planar_params
from .recovery import EpisodeRunner
from .sdf import wheel_geometry

SOLVERS = {"snopt": SnoptSolver, "ipopt": IpoptSolver}
# N m: the largest torque about the body's axis the drives may add (the ball
# then spins about it; a bound on a variable that would otherwise be free).
YAW_TORQUE_MAX = 50.0


@dataclass(frozen=True)
class BoundSettings:
    """The trajectory optimisation behind one feasibility check."""

    knots: int = 31
    min_step_s: float = 0.01
    max_step_s: float = 0.1  # the horizon is at most (knots - 1) * max_step_s
    final_tilt_deg: float = 0.0  # upright at the end, at rest
    solver: str = "snopt"
    tolerance_deg: float = 0.5  # the refinement's step above the scan's largest success
    # A solve that has not converged by then counts as infeasible.
    max_major_iterations: int = 500


class WheelLoads:
    """The contact forces of a planar motion in the plane of alpha.

    ``rows(x, tau)`` gives the constraint rows that must be >= 0 (works on
    floats and AutoDiffXd): normal forces N_i, friction margins
    mu N_i -/+ F_i, the drives' band and current margins, and the floor's
    normal force and friction margins.
    """

    def __init__(self, config: Config, alpha_deg: float):
        self.p = planar_params(config)
        robot, motor, contact = config.robot, config.motor, config.contact
        a = math.radians(alpha_deg)
        self.h = np.array([math.cos(a), math.sin(a), 0.0])  # the plane's horizontal
        self.e_p = np.array([-math.sin(a), math.cos(a), 0.0])  # tilt axis
        R, r_w = robot.ball_radius, robot.wheel_radius
        wheels = wheel_geometry(robot)
        n = np.array([w.contact_dir for w in wheels])  # 3 x 3, rows n_i (body frame)
        axle = np.array([w.axle for w in wheels])
        d = np.cross(n, axle)  # drive directions: rim velocity / (omega r_w) = a x (-n)
        c = R * n  # contact points
        # Torque on the ball from drive forces F: sum c_i x d_i F_i = -tau e_p.
        T = np.cross(c, d).T  # 3 x 3, columns c_i x d_i
        self.F_per_tau = -np.linalg.solve(T, self.e_p)  # F = F_per_tau * tau
        # A torque about the body's axis (the ball spins about it; nothing in
        # the plane changes): the drives may add one to share the traction.
        self.F_per_yaw = np.linalg.solve(T, np.array([0.0, 0.0, 1.0]))
        # Normal forces: sum(-N_i n_i + F_i d_i) = f (force on the ball, body frame)
        self.N_matrix = np.linalg.inv(-n.T)  # N = N_matrix (f - d^T F)
        self.d = d
        self.r_w = r_w
        # Wheel speeds: omega_i = (R / r_w) phi' (a_i . e_p)  (control/kinematics)
        self.omega_per_phidot = (R / r_w) * axle @ self.e_p
        self.mu_wheel = contact.roller_static_friction
        self.mu_floor = contact.floor_static_friction
        self.stall = motor.stall_torque_out
        self.w0 = motor.no_load_speed
        self.limit = motor.current_torque_limit
        self.wheel_load = self.p.m_body * self.p.g / 3  # N, a wheel's share at rest
        self.floor_load = (self.p.m_body + self.p.m_ball) * self.p.g

    def forces(self, x, tau, qdd=None, yaw=0.0):
        """(N (3), F (3), motor torques (3), wheel speeds (3), floor force
        [horizontal, vertical]) for state x = [theta, phi, theta', phi'] and
        the accelerations ``qdd`` (by default those of the planar model)."""
        p = self.p
        theta, phi, theta_d, phi_d = x
        if qdd is None:
            qdd = accelerations(p, (theta, phi), (theta_d, phi_d), tau)
        theta_dd, phi_dd = qdd
        psi = theta + phi
        psi_d, psi_dd = theta_d + phi_d, theta_dd + phi_dd
        s, c = sin(psi), cos(psi)
        # Body COM acceleration in the plane (horizontal along h, vertical).
        a_h = p.r_ball * theta_dd + p.l * (c * psi_dd - s * psi_d * psi_d)
        a_v = -p.l * (s * psi_dd + c * psi_d * psi_d)
        # Force on the ball from the wheels, world: m_B (g_vec - a_B).
        f_h = -p.m_body * a_h
        f_v = -p.m_body * (p.g + a_v)
        # In the body frame (rotated by psi about e_p): components along the
        # body's tilted horizontal h_B = c h - s z and its axis z_B = s h + c z.
        f_hB = c * f_h - s * f_v
        f_zB = s * f_h + c * f_v
        f_body = [f_hB * self.h[k] + f_zB * (1.0 if k == 2 else 0.0) for k in range(3)]
        F = [self.F_per_tau[i] * tau + self.F_per_yaw[i] * yaw for i in range(3)]
        rhs = [f_body[k] - sum(self.d[i][k] * F[i] for i in range(3)) for k in range(3)]
        N = [sum(self.N_matrix[i][k] * rhs[k] for k in range(3)) for i in range(3)]
        torque = [self.r_w * F[i] for i in range(3)]
        omega = [self.omega_per_phidot[i] * phi_d for i in range(3)]
        # Floor on ball: m_b a_ball - (force from wheels) - m_b g_vec.
        floor_h = p.m_ball * p.r_ball * theta_dd - f_h
        floor_v = -f_v + p.m_ball * p.g
        return N, F, torque, omega, (floor_h, floor_v)

    def rows(self, x, tau, qdd=None, yaw=0.0):
        N, F, torque, omega, (fh, fv) = self.forces(x, tau, qdd, yaw)
        # Each row is scaled to order one (forces by the weight they carry,
        # torques by the current limit): SNOPT converges far better so.
        fw = 1.0 / self.wheel_load
        ff = 1.0 / self.floor_load
        ft = 1.0 / self.limit
        out = []
        for i in range(3):
            out += [fw * N[i], fw * (self.mu_wheel * N[i] - F[i]),
                    fw * (self.mu_wheel * N[i] + F[i])]
            r = omega[i] / self.w0
            # stall (-1 - r) <= torque <= stall (1 - r), |torque| <= limit
            out += [ft * (self.stall * (1 - r) - torque[i]),
                    ft * (torque[i] + self.stall * (1 + r)),
                    ft * (self.limit - torque[i]), ft * (torque[i] + self.limit)]
        out += [ff * fv, ff * (self.mu_floor * fv - fh), ff * (self.mu_floor * fv + fh)]
        return out


def dynamics_residual(p, x, tau, qdd):
    """M(q) q'' - ([0, tau] - C - G - D) of the planar model (planar.py)."""
    theta, phi, theta_d, phi_d = x
    c, s = cos(theta + phi), sin(theta + phi)
    k = p.m_body * p.r_ball * p.l
    m00, m01, m11 = p.gamma1 + 2 * k * c, p.gamma2 + k * c, p.gamma2
    w = theta_d + phi_d
    gravity = p.m_body * p.g * p.l * s
    f0 = k * s * w * w + gravity - p.mu_theta * theta_d
    f1 = tau + gravity - p.mu_phi * phi_d
    return [m00 * qdd[0] + m01 * qdd[1] - f0, m01 * qdd[0] + m11 * qdd[1] - f1]


ROW_NAMES = ([f"{name}_{i}" for i in range(3) for name in
              ("normal", "friction+", "friction-", "band+", "band-", "current+", "current-")]
             + ["floor_normal", "floor_friction+", "floor_friction-"])


@dataclass
class BoundResult:
    alpha_deg: float
    beta_deg: float
    feasible: bool
    solver: str
    status: str
    wall_s: float
    time: np.ndarray | None = None  # knot times
    state: np.ndarray | None = None  # 4 x knots
    torque: np.ndarray | None = None  # knots
    yaw_torque: np.ndarray | None = None  # knots: the torque about the body's axis used


def lqr_guess(config: Config, p, x0: np.ndarray, duration: float, dt: float = 0.002):
    """The planar model under the LQR (through the speed loop, unclipped):
    a smooth first guess that ends near upright."""
    design = design_lqr(config)
    K = design.K.ravel()
    ratio = config.robot.ball_radius / config.robot.wheel_radius
    x = np.array(x0, dtype=float)
    times, states, torques = [], [], []
    for i in range(int(round(duration / dt)) + 1):
        u = -K @ x
        tau = -ratio * design.k_v * (u + ratio * x[3])
        if i % 10 == 0:
            times.append(i * dt)
            states.append(x.copy())
            torques.append(tau)
        qdd = accelerations(p, x[:2], x[2:], tau)
        x = x + dt * np.array([x[2], x[3], qdd[0], qdd[1]])
    return np.array(times), np.array(states).T, np.array(torques)


def check_recovery(config: Config, alpha_deg: float, beta_deg: float,
                   settings: BoundSettings = BoundSettings(),
                   guess: BoundResult | None = None) -> BoundResult:
    """Is there a torque history from beta (at rest) to upright at rest?"""
    if settings.solver not in SOLVERS:
        raise ValueError(f"unknown solver {settings.solver!r}: choose one of "
                         f"{', '.join(SOLVERS)}")
    solver = SOLVERS[settings.solver]()
    if not solver.available():
        raise ValueError(f"the solver {settings.solver!r} is not available in this Drake")
    loads = WheelLoads(config, alpha_deg)
    system = PlanarBallbot_[float](loads.p)
    context = system.CreateDefaultContext()
    dircol = DirectCollocation(system, context, settings.knots, settings.min_step_s,
                               settings.max_step_s,
                               input_port_index=system.get_input_port(0).get_index())
    prog = dircol.prog()
    beta = math.radians(beta_deg)
    x0 = np.array([0.0, beta, 0.0, 0.0])
    prog.AddBoundingBoxConstraint(x0, x0, dircol.initial_state())
    xf = dircol.final_state()
    final = math.radians(settings.final_tilt_deg)
    prog.AddLinearConstraint(xf[0] + xf[1] <= final)
    prog.AddLinearConstraint(xf[0] + xf[1] >= -final)
    prog.AddBoundingBoxConstraint(0.0, 0.0, xf[2:4])
    p = loads.p
    yaws = []
    for k in range(settings.knots):
        # The accelerations at each knot are decision variables tied to the
        # dynamics (M(q) q'' = f(x, tau)), so that every load row is a short
        # symbolic expression that Drake evaluates and differentiates in C++.
        x, tau = dircol.state(k), dircol.input(k)[0]
        qdd = prog.NewContinuousVariables(2, f"qdd{k}")
        for row in dynamics_residual(p, x, tau, qdd):
            prog.AddConstraint(row / p.gamma1, 0.0, 0.0)
        yaw = prog.NewContinuousVariables(1, f"yaw{k}")[0]
        yaws.append(yaw)
        prog.AddBoundingBoxConstraint(-YAW_TORQUE_MAX, YAW_TORQUE_MAX, yaw)
        for row in loads.rows(x, tau, qdd, yaw):
            prog.AddConstraint(row, 0.0, np.inf)
    # Any feasible motion will do; a small effort cost keeps it smooth.
    dircol.AddRunningCost(1e-3 * dircol.input()[0] ** 2)
    if guess is not None and guess.feasible:
        scale = beta / math.radians(guess.beta_deg)
        dircol.SetInitialTrajectory(
            PiecewisePolynomial.FirstOrderHold(guess.time, guess.torque[None, :] * scale),
            PiecewisePolynomial.FirstOrderHold(guess.time, guess.state * scale))
    else:
        times, states, torques = lqr_guess(config, loads.p, x0, duration=2.5)
        dircol.SetInitialTrajectory(
            PiecewisePolynomial.FirstOrderHold(times, torques[None, :]),
            PiecewisePolynomial.FirstOrderHold(times, states))
    start = time.perf_counter()
    options = SolverOptions()
    if settings.solver == "snopt":
        options.SetOption(SnoptSolver.id(), "Major iterations limit",
                          settings.max_major_iterations)
    else:
        options.SetOption(IpoptSolver.id(), "max_iter", 10 * settings.max_major_iterations)
    result = solver.Solve(prog, None, options)
    wall = time.perf_counter() - start
    ok = result.is_success()
    out = BoundResult(alpha_deg, beta_deg, ok, settings.solver,
                      str(result.get_solution_result()).split(".")[-1], wall)
    if ok:
        times = dircol.GetSampleTimes(result)
        out.time = np.asarray(times)
        out.state = np.asarray(dircol.GetStateSamples(result))
        out.torque = np.asarray(dircol.GetInputSamples(result))[0]
        out.yaw_torque = np.asarray(result.GetSolution(yaws))
    return out


def beta_bound(config: Config, alpha_deg: float, settings: BoundSettings = BoundSettings(),
               high_deg: float = 30.0, step_deg: float = 2.0, give_up_after: int = 3,
               progress=None) -> dict:
    """The largest beta from which a recovery was found.

    A local solver's failure is not a proof of infeasibility, and SNOPT does
    fail on some feasible problems (its iteration limit) while solving
    larger tilts, so the search does not bisect: it scans beta = step,
    2 step, ... (each from the LQR's guess, then from the last trajectory
    found if that fails) until ``give_up_after`` tilts in a row fail, then
    refines above the largest success by ``settings.tolerance_deg``.  Every
    success is a certificate (a trajectory meeting every constraint of the
    model); the result is the largest certified tilt, and
    ``beta_infeasible_deg`` the smallest tilt above it that failed.
    """
    checks = []

    def attempt(beta, best):
        r = check_recovery(config, alpha_deg, beta, settings)
        checks.append(r)
        if not r.feasible and best is not None:
            r = check_recovery(config, alpha_deg, beta, settings, guess=best)
            checks.append(r)
        if progress is not None:
            progress(r)
        return r

    best, failed_above, fails = None, None, 0
    beta = step_deg
    while beta <= high_deg + 1e-9 and fails < give_up_after:
        r = attempt(beta, best)
        if r.feasible:
            best, fails, failed_above = r, 0, None
        else:
            fails += 1
            failed_above = beta if failed_above is None else failed_above
        beta += step_deg
    if best is None:
        return {"alpha_deg": float(alpha_deg), "beta_bound_deg": 0.0,
                "beta_infeasible_deg": float(step_deg), "solver": settings.solver,
                "checks": len(checks), "wall_s": float(sum(c.wall_s for c in checks)),
                "trajectory": None}
    lo = best.beta_deg
    top = failed_above if failed_above is not None else high_deg
    beta = lo + settings.tolerance_deg
    while beta < top - 1e-9:
        r = attempt(beta, best)
        if r.feasible:
            best, lo = r, beta
        else:
            top = beta
            break
        beta += settings.tolerance_deg
    return {"alpha_deg": float(alpha_deg), "beta_bound_deg": float(lo),
            "beta_infeasible_deg": float(top), "solver": settings.solver,
            "checks": len(checks), "wall_s": float(sum(c.wall_s for c in checks)),
            "trajectory": best}


def symmetric_alpha(config: Config, alpha_deg: float) -> float:
    """The direction in [a0, a0 + 60] (a0 the first wheel's azimuth) with the
    same bound, when the wheels are 120 degrees apart (the robot is then
    symmetric under a 120-degree turn and the mirror through each wheel);
    ``alpha_deg`` itself otherwise."""
    az = sorted(a % 360.0 for a in config.robot.wheel_azimuths_deg)
    gaps = [(az[(i + 1) % 3] - az[i]) % 360.0 for i in range(3)]
    if len(az) != 3 or max(abs(g - 120.0) for g in gaps) > 1e-9:
        return float(alpha_deg)
    a0 = az[0]
    rel = (alpha_deg - a0) % 120.0
    if rel > 60.0:
        rel = 120.0 - rel
    return float(a0 + rel)


def replay_check(config: Config, row: dict, settings: BoundSettings = BoundSettings(),
                 margin_deg: float = 1.0, yaw: bool = False) -> dict:
    """The optimised trajectory from the bound minus ``margin_deg`` (solved
    from the bound's own trajectory, ``row["trajectory"]``), replayed in the
    3-D simulation (``replay``, with the plan's yaw torque if ``yaw``): did
    it recover?"""
    beta = row["beta_bound_deg"] - margin_deg
    if beta <= 0:
        return {"replay_beta_deg": beta, "replay_recovered": None}
    traj = check_recovery(config, row["alpha_deg"], beta, settings, guess=row.get("trajectory"))
    if not traj.feasible:
        return {"replay_beta_deg": beta, "replay_recovered": None,
                "replay_note": f"no trajectory at {beta:.2f} deg ({traj.status})"}
    episode = replay(config, row["alpha_deg"], traj, yaw=yaw)
    return {"replay_beta_deg": beta, "replay_recovered": episode.recovered,
            "replay_fall_reason": episode.fall_reason,
            "replay_max_tilt_deg": episode.max_tilt_deg, "replay_yaw": yaw,
            "replay_yaw_torque_max": float(np.max(np.abs(traj.yaw_torque)))}


def bound_directions(config: Config, alpha_step: float,
                     settings: BoundSettings = BoundSettings(), high_deg: float = 30.0,
                     progress: bool = True, check_replay: bool = False,
                     replay_yaw: bool = False) -> list[dict]:
    """``beta_bound`` for alpha = 0, step, ... < 360, each symmetric
    direction solved once (``symmetric_alpha``); with ``check_replay``, each
    also replayed 1 deg below its bound (``replay_check``, with the plan's
    yaw torque if ``replay_yaw``)."""
    alphas = [k * alpha_step for k in range(int(round(360.0 / alpha_step)))]
    solved: dict[float, dict] = {}
    todo = sorted({round(symmetric_alpha(config, a), 9) for a in alphas})
    bar = None
    if progress:
        bar = tqdm(total=len(todo), desc="bound directions", unit="dir")
    for a in todo:
        row = beta_bound(config, a, settings, high_deg=high_deg)
        if check_replay:
            row |= replay_check(config, row, settings, yaw=replay_yaw)
        row.pop("trajectory")
        solved[a] = row
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    rows = []
    for a in alphas:
        src = solved[round(symmetric_alpha(config, a), 9)]
        rows.append(src | {"alpha_deg": float(a), "solved_at_alpha_deg": src["alpha_deg"]})
    return rows


# --- the bound's trajectory in the 3-D simulation ---------------------------------

def replay(config: Config, alpha_deg: float, result: "BoundResult", beta_deg=None,
           duration_s: float = 5.0, yaw: bool = False):
    """The trajectory ``result`` as feed-forward with LQR tracking in the 3-D
    simulation (``controllers.tracker``), from beta_deg (default: the
    trajectory's own); an EpisodeResult.  ``yaw``: with the plan's torque
    about the body's axis."""
    runner = EpisodeRunner(config, Tracker(alpha_deg, result, yaw, yaw_speed_per_torque(
        config, alpha_deg)))
    beta = result.beta_deg if beta_deg is None else beta_deg
    return runner.run(alpha_deg, beta, duration_s)


def yaw_speed_per_torque(config: Config, alpha_deg: float) -> float:
    """The offset of the yaw virtual wheel's speed target per N m of torque
    about the body's axis: the motor torques for a unit yaw torque
    (``WheelLoads``: torque_i = r_w F_i), through the motor-to-virtual map's
    spin row, over the drives' proportional gain."""
    spin_row = virtual_from_motor(config.robot)[2]
    motor_per_yaw = config.robot.wheel_radius * WheelLoads(config, alpha_deg).F_per_yaw
    return float(spin_row @ motor_per_yaw) / config.motor.speed_gain
