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
- relaxations (the bound may be higher than any controller reaches): torque
  is commanded directly, not through the drives' speed loop; the whole
  torque history is known in advance (no feedback delay, no estimator, no
  sampling); static friction coefficients; massless wheels and rollers;
  rigid contacts (no compliance, no wheel bouncing);
- restrictions (the bound may be lower than the true limit): the motion stays
  in the plane of alpha (no yaw, no sideways excursion), the ball rolls
  without slipping on the floor, and a local solver's "infeasible" is not a
  proof; the search keeps the largest beta the solver could reach, from
  several starts with two solvers (``robust_check``).

The drives may not add a torque about the body's axis
(``BoundSettings.yaw_torque_max`` = 0).  Such a torque was once allowed as
"free" (the ball spins, the body counter-spins, nothing in the plane
changes); it is not: the body's axis is tilted by the tilt itself, so a
torque about it has a horizontal part, sin(tilt) of it, about the plane's
own horizontal, which rolls the ball and tips the body out of the plane; and
the body's counter-spin turns the wheels under the tilt.  Between the
wheels the plans that used it fell in 3-D (docs/results.md, "The limit
between the wheels").
"""

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.math import cos, sin
from pydrake.planning import DirectCollocation
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions
from pydrake.trajectories import PiecewisePolynomial
from tqdm import tqdm

from .control.kinematics import virtual_from_motor
from .control.lqr import design_lqr
from .controllers.plan_torques import PlanTorquesController
from .controllers.tracker import Tracker
from .params import Config
from .planar import PlanarBallbot_, accelerations, planar_params
from .recovery import EpisodeRunner
from .sdf import wheel_geometry

SOLVERS = {"snopt": SnoptSolver, "ipopt": IpoptSolver}
# Bounds on the collocation's variables, far outside any recovery: the ball's
# angle (rad: 60 rad is 7.5 m of rolling), the body's tilt relative to it, their
# rates (rad/s), and the accelerations (rad/s^2).
STATE_BOUNDS = np.array([60.0, 60.0, 100.0, 100.0])
QDD_BOUND = 1.0e4
# A constraint is met when violated by at most this (the rows are scaled to
# order one: forces by a wheel's load, torques by the current limit).
FEASIBILITY_TOL = 1e-6
# The knots' refinement stops here (each solve then takes minutes).
MAX_KNOTS = 61
# s: the lengths of the LQR's motion tried as first guesses (the solvers
# succeed from some and not others, differently in each direction).
GUESS_S = (2.5, 2.0, 3.0)


@dataclass(frozen=True)
class BoundSettings:
    """The trajectory optimisation behind one feasibility check."""

    knots: int = 31
    min_step_s: float = 0.01
    max_step_s: float = 0.1  # the horizon is at most (knots - 1) * max_step_s
    final_tilt_deg: float = 0.0  # upright at the end, at rest
    solver: str = "snopt"
    tolerance_deg: float = 0.25  # the refinement's step above the scan's largest success
    # A solve that has not converged by then counts as infeasible.
    max_major_iterations: int = 500
    # N m: the torque about the body's axis the drives may add.  0: such a
    # torque is not free in 3-D (docs/results.md, "The limit between the
    # wheels"): about the tilted axis it turns the body out of the plane.
    yaw_torque_max: float = 0.0
    # Each tilt from several starts and with both solvers (``robust_check``).
    multistart: bool = True
    # Repeat the refinement with 2 k - 1 knots until the figure stops moving.
    refine_knots: bool = True
    # s: the length of the LQR's motion that is the first guess (``robust_check``
    # tries each of ``GUESS_S``).
    guess_s: float = 2.5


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
        # The planar torque cannot exceed what the current limit allows the
        # most loaded drive, whatever the torque about the axis: a loose bound
        # (three times the planar-only one) for the solver.
        self.tau_bound = 3.0 * self.limit / (r_w * float(np.max(np.abs(self.F_per_tau))))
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
    # Every variable bounded (generously: no bound is active in a recovery),
    # which interior-point solvers need to converge reliably.
    for k in range(settings.knots):
        x = dircol.state(k)
        prog.AddBoundingBoxConstraint(-STATE_BOUNDS, STATE_BOUNDS, x)
        prog.AddBoundingBoxConstraint(-loads.tau_bound, loads.tau_bound, dircol.input(k))
    yaws = []
    for k in range(settings.knots):
        # The accelerations at each knot are decision variables tied to the
        # dynamics (M(q) q'' = f(x, tau)), so that every load row is a short
        # symbolic expression that Drake evaluates and differentiates in C++.
        x, tau = dircol.state(k), dircol.input(k)[0]
        qdd = prog.NewContinuousVariables(2, f"qdd{k}")
        prog.AddBoundingBoxConstraint(-QDD_BOUND, QDD_BOUND, qdd)
        for row in dynamics_residual(p, x, tau, qdd):
            prog.AddConstraint(row / p.gamma1, 0.0, 0.0)
        yaw = prog.NewContinuousVariables(1, f"yaw{k}")[0]
        yaws.append(yaw)
        prog.AddBoundingBoxConstraint(-settings.yaw_torque_max, settings.yaw_torque_max, yaw)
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
        times, states, torques = lqr_guess(config, loads.p, x0, duration=settings.guess_s)
        dircol.SetInitialTrajectory(
            PiecewisePolynomial.FirstOrderHold(times, torques[None, :]),
            PiecewisePolynomial.FirstOrderHold(times, states))
    start = time.perf_counter()
    options = SolverOptions()
    if settings.solver == "snopt":
        options.SetOption(SnoptSolver.id(), "Major iterations limit",
                          settings.max_major_iterations)
    else:
        options.SetOption(IpoptSolver.id(), "max_iter", settings.max_major_iterations)
    result = solver.Solve(prog, None, options)
    wall = time.perf_counter() - start
    ok = result.is_success()
    status = str(result.get_solution_result()).split(".")[-1]
    bad = [] if ok else result.GetInfeasibleConstraintNames(prog, FEASIBILITY_TOL)
    if not ok and not bad:
        # The solver stopped short of optimality (its iteration limit) at a
        # point that meets every constraint: for this question (is there a
        # recovery?) that point is as good a certificate as an optimum.
        ok, status = True, f"feasible ({status})"
    out = BoundResult(alpha_deg, beta_deg, ok, settings.solver, status, wall)
    if ok:
        times = dircol.GetSampleTimes(result)
        out.time = np.asarray(times)
        out.state = np.asarray(dircol.GetStateSamples(result))
        out.torque = np.asarray(dircol.GetInputSamples(result))[0]
        out.yaw_torque = np.asarray(result.GetSolution(yaws))
    return out


def other_solver(name: str) -> str:
    return "ipopt" if name == "snopt" else "snopt"


def robust_check(config: Config, alpha_deg: float, beta_deg: float,
                 settings: BoundSettings = BoundSettings(),
                 guesses: tuple = (), checks: list | None = None,
                 lqr_start: bool = True) -> BoundResult:
    """``check_recovery`` from several starts until one succeeds: each of
    ``guesses`` (plans at other tilts or directions, scaled to this tilt)
    with ``settings.solver`` and then the other solver, then the LQR's motion
    over each length of ``GUESS_S`` with ``settings.solver`` and over the
    first with the other solver (the LQR's starts are left out when
    ``lqr_start`` is False and there is a guess).  Without
    ``settings.multistart``: ``settings.solver`` from the first start only.
    Every solve is appended to ``checks``; the first success is returned,
    else the last failure."""
    first, other = settings.solver, other_solver(settings.solver)
    plans = [g for g in guesses if g is not None and g.feasible]
    attempts = [(g, solver) for g in plans for solver in (first, other)]
    if lqr_start or not plans:
        attempts += [(duration, first) for duration in GUESS_S] + [(GUESS_S[0], other)]
    if not settings.multistart:
        attempts = attempts[:1]
    result = None
    for start, solver in attempts:
        s = replace(settings, solver=solver)
        if isinstance(start, float):
            s, start = replace(s, guess_s=start), None
        result = check_recovery(config, alpha_deg, beta_deg, s, guess=start)
        if checks is not None:
            checks.append(result)
        if result.feasible:
            return result
    return result


def beta_bound(config: Config, alpha_deg: float, settings: BoundSettings = BoundSettings(),
               high_deg: float = 30.0, step_deg: float = 2.0, give_up_after: int = 2,
               progress=None, guesses: tuple = (), start_deg: float | None = None) -> dict:
    """The largest beta from which a recovery was found.

    A local solver's failure is not a proof of infeasibility, so the search
    does not bisect and does not trust one solve: every tilt is tried from
    several starts with both solvers (``robust_check``: the last success's
    plan, any ``guesses``, the LQR's motion).  It scans beta = start,
    start + step, ... (start: ``start_deg``, default ``step_deg``) until
    ``give_up_after`` tilts in a row fail, then refines above the largest
    success by ``settings.tolerance_deg``; a tilt below the result
    that failed is retried from the plan of the success above it, and is
    reported in ``failed_below_deg`` if it still fails.  With
    ``settings.refine_knots``, the refinement is repeated with 2 k - 1 knots
    (from the coarser plan) until the figure stops moving.  Every success is
    a certificate (a trajectory meeting every constraint of the model); the
    result is the largest certified tilt, ``beta_infeasible_deg`` the
    smallest tilt above it that failed.
    """
    checks: list = []

    def attempt(beta, best, s):
        # On finer knots than the scan's, from the coarser plans only.
        r = robust_check(config, alpha_deg, beta, s, (best, *guesses), checks,
                         lqr_start=s.knots == settings.knots)
        if progress is not None:
            progress(r)
        return r

    successes: dict[float, BoundResult] = {}
    failures: list[float] = []
    best, fails = None, 0
    beta = step_deg if start_deg is None else start_deg
    while beta <= high_deg + 1e-9 and fails < give_up_after:
        r = attempt(beta, best, settings)
        if r.feasible:
            best, fails = r, 0
            successes[beta] = r
        else:
            fails += 1
            failures.append(beta)
        beta += step_deg
    base = {"alpha_deg": float(alpha_deg), "solver": settings.solver,
            "yaw_torque_max": settings.yaw_torque_max}
    if best is None:
        return base | {"beta_bound_deg": 0.0, "beta_infeasible_deg": float(step_deg),
                       "knots": settings.knots, "failed_below_deg": [],
                       "checks": len(checks),
                       "wall_s": float(sum(c.wall_s for c in checks)), "trajectory": None}

    def refine(best, s, top, recheck):
        """Up from best's tilt by the tolerance while it succeeds (from best's
        plan); with ``recheck`` (other knots), best's tilt first, and down
        from it while that fails."""
        lo = best.beta_deg
        if recheck:
            r = attempt(lo, best, s)
            while not r.feasible and lo - s.tolerance_deg > 0:
                top, lo = lo, lo - s.tolerance_deg
                r = attempt(lo, best, s)
            if not r.feasible:
                return None, lo
            best = r
        beta = lo + s.tolerance_deg
        while beta < top - 1e-9:
            r = attempt(beta, best, s)
            if not r.feasible:
                return best, beta
            best = r
            beta += s.tolerance_deg
        return best, top

    top = min([f for f in failures if f > best.beta_deg], default=high_deg)
    best, top = refine(best, settings, top, False)
    s = settings
    while s.refine_knots and s.knots < MAX_KNOTS and best is not None:
        finer = replace(s, knots=2 * s.knots - 1)
        fine_best, fine_top = refine(best, finer, top + finer.tolerance_deg, True)
        moved = fine_best is None or abs(fine_best.beta_deg - best.beta_deg) > 1e-9
        if fine_best is not None:
            best, top, s = fine_best, fine_top, finer
        if not moved:
            break
    if best is None:
        return base | {"beta_bound_deg": 0.0, "beta_infeasible_deg": float(step_deg),
                       "knots": s.knots, "failed_below_deg": [], "checks": len(checks),
                       "wall_s": float(sum(c.wall_s for c in checks)), "trajectory": None}
    # A failure below the result: retried from the plan just above it.
    failed_below = []
    for f in sorted(f for f in failures if f < best.beta_deg):
        above = min((b for b in successes if b > f), default=None)
        r = robust_check(config, alpha_deg, f, s,
                         (successes.get(above), best, *guesses), checks)
        if not r.feasible:
            failed_below.append(float(f))
    return base | {"beta_bound_deg": float(best.beta_deg), "beta_infeasible_deg": float(top),
                   "knots": s.knots, "failed_below_deg": failed_below,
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
                 margin_deg: float = 1.0, yaw: bool = False,
                 edge_step_deg: float | None = 0.5) -> dict:
    """The optimised trajectory from the bound minus ``margin_deg`` (solved
    from the bound's own trajectory, ``row["trajectory"]``), replayed in the
    3-D simulation (``replay``, with the plan's yaw torque if ``yaw``): did
    it recover?  With ``edge_step_deg``, also ``replay_edge_deg``: the
    largest tilt on that step below the bound whose plan recovers in 3-D
    (``replay_edge``)."""
    beta = row["beta_bound_deg"] - margin_deg
    if beta <= 0:
        return {"replay_beta_deg": beta, "replay_recovered": None}
    settings = replace(settings, knots=row.get("knots", settings.knots))
    traj = robust_check(config, row["alpha_deg"], beta, settings, (row.get("trajectory"),))
    if not traj.feasible:
        return {"replay_beta_deg": beta, "replay_recovered": None,
                "replay_note": f"no trajectory at {beta:.2f} deg ({traj.status})"}
    episode = replay(config, row["alpha_deg"], traj, yaw=yaw)
    out = {"replay_beta_deg": beta, "replay_recovered": episode.recovered,
           "replay_fall_reason": episode.fall_reason,
           "replay_max_tilt_deg": episode.max_tilt_deg, "replay_yaw": yaw,
           "replay_yaw_torque_max": float(np.max(np.abs(traj.yaw_torque)))}
    if edge_step_deg:
        out["replay_edge_deg"] = replay_edge(config, row, settings, traj, episode.recovered,
                                             margin_deg, edge_step_deg, yaw)
    return out


def replay_edge(config: Config, row: dict, settings: BoundSettings, plan: BoundResult,
                recovered: bool, margin_deg: float, step_deg: float, yaw: bool,
                max_margin_deg: float = 3.0) -> float | None:
    """The largest tilt, on steps of ``step_deg`` below the bound, from which
    the bound's plan recovers when replayed in 3-D: up from ``plan`` (at the
    bound minus ``margin_deg``) if that recovered, else down, to at most
    ``max_margin_deg`` below the bound (None: none there)."""
    bound = row["beta_bound_deg"]
    found = plan.beta_deg if recovered else None
    guess = plan
    k = 1
    while True:
        margin = margin_deg - k * step_deg if recovered else margin_deg + k * step_deg
        if margin < -1e-9 or margin > max_margin_deg + 1e-9:
            return found
        beta = bound - margin
        traj = robust_check(config, row["alpha_deg"], beta, settings, (guess,))
        if not traj.feasible:
            return found
        guess = traj
        ok = replay(config, row["alpha_deg"], traj, yaw=yaw).recovered
        if recovered and not ok:
            return found
        if ok:
            found = beta
            if not recovered:
                return found
        k += 1


def bound_directions(config: Config, alpha_step: float,
                     settings: BoundSettings = BoundSettings(), high_deg: float = 30.0,
                     progress: bool = True, check_replay: bool = False,
                     replay_yaw: bool = False, start_deg: float | None = None,
                     fold: bool = True) -> list[dict]:
    """``beta_bound`` for alpha = 0, step, ... < 360, each symmetric
    direction solved once (``symmetric_alpha``), or with ``fold`` False
    every direction (to show that the images agree); with ``check_replay``,
    each also replayed 1 deg below its bound (``replay_check``, with the
    plan's yaw torque if ``replay_yaw``)."""
    alphas = [k * alpha_step for k in range(int(round(360.0 / alpha_step)))]
    solved: dict[float, dict] = {}

    def source(a):
        return round(symmetric_alpha(config, a) if fold else a, 9)

    todo = sorted({source(a) for a in alphas})
    bar = None
    if progress:
        bar = tqdm(total=len(todo), desc="bound directions", unit="dir")
    for a in todo:
        row = beta_bound(config, a, settings, high_deg=high_deg, start_deg=start_deg)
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
        src = solved[source(a)]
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


def plan_motor_torques(config: Config, alpha_deg: float, result: "BoundResult",
                       yaw: bool = True) -> np.ndarray:
    """3 x knots: each drive's torque along the plan (``WheelLoads``:
    r_w F_i), with the plan's torque about the body's axis if ``yaw``."""
    loads = WheelLoads(config, alpha_deg)
    yaw_torque = result.yaw_torque if yaw and result.yaw_torque is not None else 0.0 * result.torque
    return config.robot.wheel_radius * (np.outer(loads.F_per_tau, result.torque)
                                        + np.outer(loads.F_per_yaw, yaw_torque))


def open_loop(config: Config, alpha_deg: float, result: "BoundResult",
              duration_s: float = 0.3, yaw: bool = True):
    """The plan's motor torques applied without feedback in the 3-D
    simulation for ``duration_s`` (``controllers.plan_torques``): an
    EpisodeResult with its trajectory (does the robot move as planned?)."""
    runner = EpisodeRunner(config, PlanTorquesController(
        plan_motor_torques(config, alpha_deg, result, yaw), result.time))
    return runner.run(alpha_deg, result.beta_deg, duration_s)
