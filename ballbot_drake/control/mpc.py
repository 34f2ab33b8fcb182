"""A constrained linear MPC for balance, beside the LQR.

Prediction model: the LQR's design model (the planar model closed with the
drives' speed loop, ``lqr.build_design_model``), linearised by Drake about
upright and discretised with a zero-order hold at ``mpc.step_s``, once per
plane; the planes share the three drives.  State x = [sagittal (theta, phi,
theta', phi'), coronal (...)], input u = the virtual-wheel target speeds
[sagittal, coronal] (rad/s), the yaw target stays zero as for the LQR.

Limits: the drives' torque, tau_i = k (target_i - omega_i) (``motors``),
must lie in the DC band and under the current limit at every knot::

    -tau_s <= k (t_i - w_i) + tau_s w_i / w_0 <= tau_s   (torque-speed band)
    -tau_I <= k (t_i - w_i)                   <= tau_I   (current limit)

with t = J [u, 0] the commanded wheel speeds and w = J v the wheel speeds:
at knot 0 the measured ones, further on those the model predicts,
v = -(R / r_w) [phi'_sag, phi'_cor] (the yaw part held at its measured
value).  Both rows are linear in (x, u), so each period is one QP::

    min  sum_k x_k' Q x_k + u_k' R u_k  +  x_N' P x_N
    s.t. x_{k+1} = A x_k + B u_k,  the limits at k = 0 .. N-1,

with Q, R the LQR's weights times the step and P the discrete Riccati
solution, so that without active limits the MPC is the discrete-time LQR
of the same weights (at 0.02 s its gain is about 10 % below the continuous
LQR's) and rests like it.  It is solved by OSQP (or Clarabel / SCS) from the Drake
wheel, warm-started with the previous solution shifted by one step; only the
linear cost and the constraint bounds change from one period to the next.
Where the unconstrained optimum (a linear map of x0) already satisfies every
limit, it is the solution and no solver is called (near rest, always).  If a solve fails
(no plan meets the limits over the whole horizon: a wheel is predicted
beyond what its drive can hold), the MPC meets the limits at knot 0 only
(a second QP, counted as a failure); if even that fails (the drives' bands
are empty at the measured wheel speeds), it gives the LQR's u = -K x.
"""

import time

import numpy as np
from pydrake.solvers import (
    ClarabelSolver,
    MathematicalProgram,
    OsqpSolver,
    ScsSolver,
    SolverOptions,
)
from pydrake.systems.framework import LeafSystem
from scipy.linalg import expm, solve_discrete_are

from ..params import Config
from .kinematics import omni_jacobian
from .lqr import design_lqr

# N m: how far inside each torque limit the plan keeps.  OSQP at eps 1e-5
# meets the rows to ~3e-5 N m; the current limit is 1.75 N m.
TORQUE_TOL = 1e-4

SOLVERS = {"osqp": OsqpSolver, "clarabel": ClarabelSolver, "scs": ScsSolver}


def discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (the exact one for a held input)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


class MpcProblem:
    """The QP of one period, built once; ``solve`` updates its data.

    Condensed: the decision is U = [u_0 .. u_{N-1}] (2 each); the states
    follow as X = Phi x0 + Gamma U, so only the linear cost term and the
    constraint bounds depend on (x0, measured wheel speeds).
    """

    def __init__(self, config: Config):
        mpc = config.mpc
        design = design_lqr(config)
        self.K = design.K.ravel()
        self.N = N = mpc.horizon_steps
        dt = mpc.step_s
        Ad1, Bd1 = discretize(design.A, design.B, dt)
        Ad = np.kron(np.eye(2), Ad1)  # two planes: 8 x 8
        Bd = np.kron(np.eye(2), Bd1)  # 8 x 2
        Q1 = np.diag(np.asarray(mpc.q_diag, dtype=float)) * dt
        R1 = np.array([[mpc.r]]) * dt
        P1 = solve_discrete_are(Ad1, Bd1, Q1, R1)
        Q, R, P = (np.kron(np.eye(2), M) for M in (Q1, R1, P1))
        nu = 2 * N
        # X = [x_1 .. x_N] = Phi x0 + Gamma U
        Phi = np.zeros((8 * N, 8))
        Gamma = np.zeros((8 * N, nu))
        power = np.eye(8)
        for j in range(N):
            power = Ad @ power
            Phi[8 * j:8 * j + 8] = power
            for i in range(j + 1):
                Gamma[8 * j:8 * j + 8, 2 * i:2 * i + 2] = np.linalg.matrix_power(Ad, j - i) @ Bd
        Qbar = np.zeros((8 * N, 8 * N))
        for j in range(N):
            Qbar[8 * j:8 * j + 8, 8 * j:8 * j + 8] = P if j == N - 1 else Q
        Rbar = np.kron(np.eye(N), R)
        self.H = 2 * (Gamma.T @ Qbar @ Gamma + Rbar)
        self.H = 0.5 * (self.H + self.H.T)
        self.F = 2 * Gamma.T @ Qbar @ Phi  # linear term = F x0

        # Drives: wheel-side gain, band and current limit.
        motor = config.motor
        k = motor.speed_gain
        self.k, w0 = k, motor.no_load_speed
        # Each limit is tightened by the solver's tolerance on the torque rows,
        # so that a plan that meets them to that tolerance stays inside.
        self.stall = motor.stall_torque_out * mpc.limit_margin - TORQUE_TOL
        self.limit = motor.current_torque_limit * mpc.limit_margin - TORQUE_TOL
        J = omni_jacobian(config.robot)
        self.J = J
        ratio = config.robot.ball_radius / config.robot.wheel_radius
        # Wheel speeds from a planar state: w = W x (+ the yaw part).
        W = np.zeros((3, 8))
        W[:, 3] = -ratio * J[:, 0]
        W[:, 7] = -ratio * J[:, 1]
        self.W = W
        self.band_w = band_w = -k + motor.stall_torque_out / w0
        # Limit rows per knot j: 3 band rows, 3 current rows:
        #   band:    k Jp u_j + band_w w_j,   current: k Jp u_j - k w_j,
        # w_0 measured; w_j = W x_j + w_yaw for j >= 1.
        Jp = J[:, :2]
        G = np.zeros((6 * N, nu))
        self.Gx = np.zeros((6 * N, 8))  # x0 dependence through predicted w
        for j in range(N):
            r0 = 6 * j
            G[r0:r0 + 3, 2 * j:2 * j + 2] = k * Jp
            G[r0 + 3:r0 + 6, 2 * j:2 * j + 2] = k * Jp
            if j > 0:
                Gam = Gamma[8 * (j - 1):8 * j]
                G[r0:r0 + 3] += band_w * W @ Gam
                G[r0 + 3:r0 + 6] += -k * W @ Gam
                self.Gx[r0:r0 + 3] = band_w * W @ Phi[8 * (j - 1):8 * j]
                self.Gx[r0 + 3:r0 + 6] = -k * W @ Phi[8 * (j - 1):8 * j]
        self.G = G
        # Bounds: -lim - offset <= G U <= lim - offset, offset linear in the
        # state and the measured wheel speeds (``_update``).
        self._lim = np.tile(np.r_[np.full(3, self.stall), np.full(3, self.limit)], N)
        rows = np.r_[band_w * np.eye(3), -k * np.eye(3)]  # 6 x 3, one knot
        self._E_meas = np.zeros((6 * N, 3))
        self._E_meas[:6] = rows
        self._E_yaw = np.tile(rows, (N, 1))
        self._E_yaw[:6] = 0.0
        # The unconstrained optimum U = M x0: where it satisfies every limit
        # it is the QP's solution (a convex QP), and no solver is called.
        self.M = -np.linalg.solve(self.H, self.F)
        self.prog = prog = MathematicalProgram()
        self.u = u = prog.NewContinuousVariables(nu, "u")
        self.cost = prog.AddQuadraticCost(self.H, np.zeros(nu), u, is_convex=True)
        self.lb = np.zeros(6 * N)
        self.ub = np.zeros(6 * N)
        self.constraint = prog.AddLinearConstraint(G, self.lb, self.ub, u)
        # The fallback: the same cost, the limits at knot 0 only (feasible
        # whenever the drives' bands at the measured speeds are not empty).
        self.prog0 = prog0 = MathematicalProgram()
        self.u0 = prog0.NewContinuousVariables(nu, "u")
        self.cost0 = prog0.AddQuadraticCost(self.H, np.zeros(nu), self.u0, is_convex=True)
        self.constraint0 = prog0.AddLinearConstraint(G[:6], self.lb[:6], self.ub[:6], self.u0)
        if mpc.solver not in SOLVERS:
            raise ValueError(f"unknown MPC solver {mpc.solver!r}: choose one of "
                             f"{', '.join(SOLVERS)}")
        self.solver = SOLVERS[mpc.solver]()
        if not self.solver.available():
            raise ValueError(f"the MPC solver {mpc.solver!r} is not available in this Drake")
        self.options = SolverOptions()
        if mpc.solver == "osqp":
            sid = OsqpSolver.id()
            # eps 1e-5: the torque rows hold to ~3e-5 N m (TORQUE_TOL covers
            # it); polishing would print to stdout when it finds no active
            # set, and is not needed at this accuracy.
            for name, value in (("verbose", 0), ("polishing", 0), ("eps_abs", 1e-5),
                                ("eps_rel", 1e-5), ("max_iter", 10000)):
                self.options.SetOption(sid, name, value)
        self.guess = np.zeros(nu)
        self.solve_times: list[float] = []
        self.failures = 0
        self.unconstrained = 0
        self.commands: list[tuple[np.ndarray, np.ndarray]] = []  # (w measured, u) per solve
        self.called: list[bool] = []  # per solve: was a QP solver called (a limit active)?

    def reset(self) -> None:
        self.guess[:] = 0.0
        self.solve_times.clear()
        self.failures = 0
        self.unconstrained = 0
        self.commands.clear()
        self.called.clear()

    def stats(self) -> dict:
        """Solves since the last reset: count, wall ms (median, p95, max),
        failures (the horizon's QP infeasible, knot 0 alone used)."""
        t = np.asarray(self.solve_times) * 1e3
        if t.size == 0:
            return {"solves": 0, "failures": self.failures}
        return {"solves": int(t.size), "unconstrained": int(self.unconstrained),
                "median_ms": float(np.median(t)),
                "p95_ms": float(np.percentile(t, 95)), "max_ms": float(t.max()),
                "failures": int(self.failures)}

    def _update(self, x0: np.ndarray, w_meas: np.ndarray) -> None:
        # Knot 0 reads the measured wheel speeds; later knots the predicted
        # ones (in Gx) plus the yaw part, not predicted but held.
        w_yaw = w_meas - self.W @ x0
        offset = self.Gx @ x0 + self._E_meas @ w_meas + self._E_yaw @ w_yaw
        self.lb[:] = -self._lim - offset
        self.ub[:] = self._lim - offset
        self.constraint.evaluator().set_bounds(self.lb, self.ub)
        self._linear = self.F @ x0
        self.cost.evaluator().UpdateCoefficients(self.H, self._linear)

    def solve(self, x0: np.ndarray, w_meas: np.ndarray) -> tuple[np.ndarray, bool]:
        """The first input of the plan, and whether the solve succeeded."""
        x0 = np.asarray(x0, dtype=float)
        w_meas = np.asarray(w_meas, dtype=float)
        start = time.perf_counter()
        self._update(x0, w_meas)
        u0 = self._plan(x0)
        self.solve_times.append(time.perf_counter() - start)
        self.commands.append((w_meas, u0))
        return u0, self._ok

    def _plan(self, x0: np.ndarray) -> np.ndarray:
        U = self.M @ x0
        g = self.G @ U
        self._ok = True
        free = bool(np.all(g >= self.lb) and np.all(g <= self.ub))
        self.called.append(not free)
        if free:
            self.unconstrained += 1
        else:
            result = self.solver.Solve(self.prog, self.guess, self.options)
            if result.is_success():
                U = result.GetSolution(self.u)
            else:
                # No plan meets the limits over the horizon (a wheel is
                # predicted beyond what its drive can hold): meet them now.
                self.failures += 1
                self.constraint0.evaluator().set_bounds(self.lb[:6], self.ub[:6])
                self.cost0.evaluator().UpdateCoefficients(self.H, self._linear)
                result = self.solver.Solve(self.prog0, self.guess, self.options)
                if not result.is_success():
                    # Not even now: the drives' bands are empty at these
                    # wheel speeds.  The LQR's command; the drives clip it.
                    self._ok = False
                    self.guess[:] = 0.0
                    return np.array([-self.K @ x0[0:4], -self.K @ x0[4:8]])
                U = result.GetSolution(self.u0)
        # Shift the plan by one step for the next warm start.
        self.guess[:-2] = U[2:]
        self.guess[-2:] = U[-2:]
        return U[0:2].copy()

    def torques(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The drives' desired torques for command u at wheel speeds w."""
        return self.k * (self.J[:, :2] @ u - w)


class MpcController(LeafSystem):
    """The MPC as a discrete system at the balance period.

    Inputs "planar_state" (8) and "wheel_speed" (3, measured); output
    "virtual_wheel_target" (3: sagittal, coronal, yaw = 0), held between
    solves.  ``problem`` keeps the solve times and the failure count.
    """

    def __init__(self, config: Config):
        super().__init__()
        self.problem = MpcProblem(config)
        self._x = self.DeclareVectorInputPort("planar_state", 8)
        self._w = self.DeclareVectorInputPort("wheel_speed", 3)
        self._held = self.DeclareDiscreteState(3)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.controller.period, 0.0, self._update)
        self.DeclareStateOutputPort("virtual_wheel_target", self._held)

    def _update(self, context, state):
        if context.get_time() == 0.0:
            self.problem.guess[:] = 0.0
        u, _ = self.problem.solve(self._x.Eval(context), self._w.Eval(context))
        state.get_mutable_discrete_state(self._held).set_value([u[0], u[1], 0.0])
