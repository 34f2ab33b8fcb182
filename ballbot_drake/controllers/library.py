""""library": a library of optimal recoveries, each stabilised by a
time-varying LQR, chosen from the estimated state (in the spirit of LQR-trees).

The plans (``plan_library``, ``ballbot library build``) are the bound's
trajectory optimisation from rest at a grid of tilts in the distinct
directions of the robot's symmetry (alpha in [90, 150] for the default
wheels), each in the vertical plane of its alpha: times, the planar state
x = [theta, phi, theta', phi'] and the torque tau on phi.  A plan is valid in
every direction its alpha's orbit under the symmetry holds (the planar motion
is the same, moved), so the library covers all directions: its images.

Along each plan, Drake's ``FiniteHorizonLinearQuadraticRegulator`` on the
LQR's design model (``control.lqr.build_design_model``: the planar model
closed with the drives' speed loop, input the virtual wheel's target u) with
the balance LQR's Q and R and Qf = the LQR's S gives K(t), S(t) and the
feed-forward u_ref(t) (the plan's u_ff = -(R/r_w) phi' - tau / ((R/r_w) k_v)
with the TVLQR's affine correction), sampled on a fine grid and shipped with
the plan.

Each balance period (``LibraryController``), from the estimator's
``planar_state`` (8: sagittal then coronal):

- the in-plane and perpendicular states of an image in direction a:
  x_par = c x_s + s x_c, x_perp = -s x_s + c x_c (c, s: cos, sin a);
- the ball's position does not count: the dynamics do not change when the
  ball's angle moves by d with the tilt kept, x -> x + d v, v = [1, -1, 0, 0],
  so the cost-to-go of an image at plan time t is minimised over d,
  V = min_d (e - d v)' S(t) (e - d v) + x_perp' M x_perp, e = x_par - x_ref(t),
  M the LQR's S with the position likewise free; the choice is the image and
  time of least V, and d becomes the plan's anchor (where its ball starts);
- the active plan is kept (its time advancing with the clock) while its V
  (anchored) stays below ``neighbourhood`` (a level given as the tilt of the
  LQR's set x' S x <= level, like ``settled.py``'s); else the choice is made
  again (the active plan, at its time, is a candidate);
- near upright, when the LQR's own cost-to-go (the ball's position free) is
  below its value at rest at ``lqr_tilt_deg``, or once the plan has run out,
  the plain LQR takes over, about where the ball is (the anchor minimising
  its cost-to-go), and after a plan that anchor follows the ball (the state
  is in the body's heading frame, which turns with the body's yaw, so a fixed
  anchor far from the origin would move); from an episode's start, before
  any plan, it is the origin, as for the plain LQR.  A plan is chosen again
  only when the LQR's cost-to-go (position free) exceeds its value at rest
  at ``lqr_exit_tilt_deg`` (8 deg: a push).  (``settled.py``'s level, a set whose
  largest tilt is 4 deg, holds only ~0.4 deg at rest: too small here.)
- the command: u = u_ref(t) - K(t) (x_par - d v - x_ref(t)) in the plan's
  plane, the LQR in the perpendicular one, mapped back to the sagittal and
  coronal targets (as tracker.py); the yaw target zero.

A missing, corrupt or foreign plan file is a ``LibraryFileError`` (one line;
the CLI exits 2).
"""

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..paths import PACKAGE_DIR
from ..symmetry import direction_orbit
from .base import Controller, ControllerPorts, register
from .lqr import BALL_SHIFT

DEFAULT_LIBRARY = PACKAGE_DIR / "data" / "library_plans.npz"
FORMAT = 1
V = BALL_SHIFT  # the ball's angle moved, the tilt kept (lqr.py)
GRID_DT = 0.01  # s: the TVLQR's samples (the balance period)
_TRIU = np.triu_indices(4)


class LibraryFileError(ValueError):
    """A plan file that is missing, unreadable, or made for another robot."""


@dataclass
class Plan:
    """One plan from rest at ``beta_deg`` toward ``alpha_deg`` and its TVLQR."""

    alpha_deg: float
    beta_deg: float
    time: np.ndarray  # knots
    state: np.ndarray  # 4 x knots
    torque: np.ndarray  # knots
    # The TVLQR sampled on ``grid`` (None until ``attach_tvlqr``).
    grid: np.ndarray | None = None  # m
    x_ref: np.ndarray | None = None  # m x 4
    u_ref: np.ndarray | None = None  # m: u0 - k0
    K: np.ndarray | None = None  # m x 4
    S: np.ndarray | None = None  # m x 4 x 4

    @classmethod
    def from_bound(cls, result) -> "Plan":
        return cls(float(result.alpha_deg), float(result.beta_deg),
                   np.asarray(result.time, float), np.asarray(result.state, float),
                   np.asarray(result.torque, float))

    def attach_tvlqr(self, grid, x_ref, u_ref, K, S) -> None:
        self.grid, self.x_ref, self.u_ref, self.K, self.S = grid, x_ref, u_ref, K, S

    @property
    def duration(self) -> float:
        return float(self.time[-1])


@dataclass
class PlanLibrary:
    plans: list[Plan]
    meta: dict = field(default_factory=dict)


# --- what a library was made for, and its file -----------------------------------

def made_for(config) -> dict:
    """The model the plans and their TVLQR depend on: the planar parameters,
    the drives' speed loop and limits, the LQR's weights; and its hash."""
    from ..control.lqr import build_design_model
    from ..planar import planar_params

    _, params, k_v = build_design_model(config)
    model = {"planar": {k: round(float(v), 12) for k, v in asdict(planar_params(config)).items()},
             "k_v": round(float(k_v), 12),
             "ratio": round(config.robot.ball_radius / config.robot.wheel_radius, 12),
             "q_diag": [float(q) for q in config.controller.q_diag],
             "r": float(config.controller.r),
             "wheel_azimuths_deg": [float(a) for a in config.robot.wheel_azimuths_deg]}
    digest = hashlib.sha256(json.dumps(model, sort_keys=True).encode()).hexdigest()[:16]
    limits = {"current_limit": config.motor.current_limit,
              "stall_torque_out": config.motor.stall_torque_out,
              "no_load_speed": config.motor.no_load_speed,
              "roller_static_friction": config.contact.roller_static_friction,
              "floor_static_friction": config.contact.floor_static_friction}
    return {"model_hash": digest, "model": model, "limits": limits}


def save_library(lib: PlanLibrary, path) -> None:
    """An npz file: the plans, their TVLQR (float32) and the metadata (JSON)."""
    arrays = {"meta": np.array(json.dumps(lib.meta | {"format": FORMAT})),
              "count": np.array(len(lib.plans))}
    for i, p in enumerate(lib.plans):
        if p.grid is None:
            raise ValueError("a plan without its TVLQR")
        arrays |= {f"p{i}_ab": np.array([p.alpha_deg, p.beta_deg]),
                   f"p{i}_time": p.time, f"p{i}_state": p.state, f"p{i}_torque": p.torque,
                   f"p{i}_grid": p.grid, f"p{i}_x": p.x_ref.astype(np.float32),
                   f"p{i}_u": p.u_ref.astype(np.float32), f"p{i}_K": p.K.astype(np.float32),
                   f"p{i}_S": p.S[:, _TRIU[0], _TRIU[1]].astype(np.float32)}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)


def load_library(path=None, config=None) -> PlanLibrary:
    """The plans of ``path`` (default: the shipped file); with ``config``,
    refused unless made for its model (``made_for``)."""
    path = Path(DEFAULT_LIBRARY if path is None else path)
    if not path.is_file():
        raise LibraryFileError(f"plan file {path} not found (make one with: ballbot library "
                               "build --out PATH)")
    try:
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            plans = []
            for i in range(int(f["count"])):
                alpha, beta = f[f"p{i}_ab"]
                S = np.zeros((len(f[f"p{i}_grid"]), 4, 4))
                S[:, _TRIU[0], _TRIU[1]] = f[f"p{i}_S"]
                S = S + np.triu(S, 1).transpose(0, 2, 1)
                p = Plan(float(alpha), float(beta), f[f"p{i}_time"], f[f"p{i}_state"],
                         f[f"p{i}_torque"])
                p.attach_tvlqr(np.asarray(f[f"p{i}_grid"], float),
                               np.asarray(f[f"p{i}_x"], float),
                               np.asarray(f[f"p{i}_u"], float),
                               np.asarray(f[f"p{i}_K"], float), S)
                plans.append(p)
    except Exception as err:  # zip, key, JSON or shape errors: a corrupt file
        raise LibraryFileError(f"plan file {path} is not a readable plan library "
                               f"({type(err).__name__}: {err})".replace("\n", " ")) from None
    if meta.get("format") != FORMAT or not plans:
        raise LibraryFileError(f"plan file {path} has format {meta.get('format')!r} or no "
                               f"plans (this version reads format {FORMAT})")
    if config is not None:
        want = made_for(config)["model_hash"]
        have = meta.get("made_for", {}).get("model_hash")
        if have != want:
            raise LibraryFileError(f"plan file {path} was made for another model (hash {have}, "
                                   f"this config's is {want}): rebuild it with ballbot library "
                                   "build")
    return PlanLibrary(plans, meta)


# --- the TVLQR along a plan ---------------------------------------------------------

def feed_forward(config, k_v: float, plan: Plan) -> np.ndarray:
    """u_ff at the plan's knots: the target speed the drives' loop turns into tau."""
    ratio = config.robot.ball_radius / config.robot.wheel_radius
    return -ratio * plan.state[3] - plan.torque / (ratio * k_v)


def tvlqr(config, plan: Plan, dt: float | None = None):
    """Drake's FiniteHorizonLinearQuadraticRegulator along ``plan`` on the
    LQR's design model, Q and R the LQR's, Qf its S: (grid, x_ref (m x 4),
    u_ref (m), K (m x 4), S (m x 4 x 4)) on a grid of ``dt`` (default GRID_DT)."""
    from pydrake.systems.controllers import (
        FiniteHorizonLinearQuadraticRegulator,
        FiniteHorizonLinearQuadraticRegulatorOptions,
    )
    from pydrake.trajectories import PiecewisePolynomial

    from ..control.lqr import build_design_model, design_lqr
    from ..planar import accelerations

    design = design_lqr(config)
    model, params, k_v = build_design_model(config)
    st = plan.state
    qdd = np.array([accelerations(params, st[:2, k], st[2:, k], plan.torque[k])
                    for k in range(st.shape[1])]).T
    xdot = np.vstack([st[2:], qdd])
    x0 = PiecewisePolynomial.CubicHermite(plan.time, st, xdot)
    u0 = PiecewisePolynomial.FirstOrderHold(plan.time, feed_forward(config, k_v, plan)[None, :])
    options = FiniteHorizonLinearQuadraticRegulatorOptions()
    options.x0, options.u0, options.Qf = x0, u0, design.S
    result = FiniteHorizonLinearQuadraticRegulator(
        model, model.CreateDefaultContext(), plan.time[0], plan.time[-1], design.Q, design.R,
        options)
    dt = GRID_DT if dt is None else dt
    tf = plan.duration
    grid = np.append(np.arange(0.0, tf - 1e-9, dt), tf)
    x_ref = np.array([x0.value(t).ravel() for t in grid])
    u_ref = np.array([u0.value(t)[0, 0] - result.k0.value(t)[0, 0] for t in grid])
    K = np.array([result.K.value(t).ravel() for t in grid])
    S = np.array([result.S.value(t) for t in grid])
    return grid, x_ref, u_ref, K, S


def position_free(S: np.ndarray) -> np.ndarray:
    """S with the ball's position free: min_d (e - d v)' S (e - d v) = e' M e
    (works on stacks ... x 4 x 4)."""
    Sv = S @ V
    return S - Sv[..., :, None] * Sv[..., None, :] / (Sv @ V)[..., None, None]


# --- the choice ---------------------------------------------------------------------

@dataclass
class Choice:
    image: int  # index into ``LibraryPolicy.images``
    point: int  # index into that plan's grid
    value: float  # V
    offset: float  # d: the plan's anchor in its plane (rad of the ball's angle)
    perp_offset: float  # the perpendicular plane's anchor (likewise free)


class LibraryPolicy:
    """The library unfolded over the symmetry, and the choice and the command
    as plain functions of the planar state (the system below holds the mode)."""

    def __init__(self, config, library: PlanLibrary, neighbourhood: float = 6.0,
                 lqr_tilt_deg: float = 3.0, choice_stride: int = 2,
                 lqr_exit_tilt_deg: float = 8.0):
        from ..control.lqr import design_lqr

        design = design_lqr(config)
        self.K_lqr = design.K.ravel()
        self.S_lqr = design.S
        self.M_lqr = position_free(design.S)
        self._Sv_lqr, self._vSv_lqr = design.S @ V, float(V @ design.S @ V)
        self.neighbourhood = float(neighbourhood)
        # The level of V_free (the LQR's cost-to-go, position free) at rest at
        # lqr_tilt_deg: x = [0, tilt, 0, 0] gives M[1, 1] tilt^2.
        self.lqr_level = float(self.M_lqr[1, 1]) * math.radians(lqr_tilt_deg) ** 2
        # Once it has taken over, the LQR keeps the robot until V_free exceeds
        # its value at rest at lqr_exit_tilt_deg (a push, a tilt it might not
        # recover from): without that margin the choice chattered near
        # upright and the robot never came to rest.
        self.lqr_exit_level = float(self.M_lqr[1, 1]) * math.radians(lqr_exit_tilt_deg) ** 2
        self.plans = library.plans
        # images: (direction deg, plan index); the choice's points per plan
        self.images: list[tuple[float, int]] = []
        azimuths = config.robot.wheel_azimuths_deg
        self._cs = []
        for i, p in enumerate(self.plans):
            for a in direction_orbit(p.alpha_deg, azimuths):
                self.images.append((float(a), i))
                r = math.radians(a)
                self._cs.append((math.cos(r), math.sin(r)))
        self._cs = np.array(self._cs)
        # The candidates, grouped by the plans' direction (the images of a group
        # share their directions): per group the directions' images (cos, sin,
        # and for each plan its image index) and the plans' points stacked
        # (every choice_stride-th sample and the last): plan, sample, x_ref, M.
        self._groups = []
        for alpha in sorted({p.alpha_deg for p in self.plans}):
            members = [i for i, p in enumerate(self.plans) if p.alpha_deg == alpha]
            dirs = direction_orbit(alpha, azimuths)
            image_of = {(a, i): k for k, (a, i) in enumerate(self.images)}
            table = np.array([[image_of[(float(a), i)] for i in members] for a in dirs])
            plan_of, sample, xr, S = [], [], [], []
            for col, i in enumerate(members):
                p = self.plans[i]
                idx = np.unique(np.append(np.arange(0, len(p.grid), choice_stride),
                                          len(p.grid) - 1))
                plan_of.append(np.full(idx.size, col))
                sample.append(idx)
                xr.append(p.x_ref[idx])
                S.append(p.S[idx])
            S = np.concatenate(S)
            self._groups.append((self._cs[table[:, 0]], table, np.concatenate(plan_of),
                                 np.concatenate(sample), np.concatenate(xr),
                                 position_free(S), S @ V, (S @ V) @ V))
        self._image_plan = np.array([i for _, i in self.images])

    # planes -------------------------------------------------------------------
    def split(self, image: int, x8):
        c, s = self._cs[image]
        xs, xc = x8[0:4], x8[4:8]
        return c * xs + s * xc, -s * xs + c * xc

    def join(self, image: int, par, perp):
        c, s = self._cs[image]
        return c * par - s * perp, s * par + c * perp

    # values -------------------------------------------------------------------
    def lqr_free_value(self, x8) -> float:
        """The LQR's cost-to-go with the ball's position free (per plane)."""
        return float(x8[0:4] @ self.M_lqr @ x8[0:4] + x8[4:8] @ self.M_lqr @ x8[4:8])

    def lqr_anchor(self, x8):
        """The anchor (sagittal, coronal) nearest the state in the LQR's cost."""
        return np.array([self._Sv_lqr @ x8[0:4], self._Sv_lqr @ x8[4:8]]) / self._vSv_lqr

    def plan_value(self, image: int, point: int, x8, offset: float, perp_anchor: float):
        """V of the image at a grid point, anchored at ``offset`` in its plane."""
        p = self.plans[self._image_plan[image]]
        par, perp = self.split(image, x8)
        e = par - offset * V - p.x_ref[point]
        ep = perp - perp_anchor * V
        return float(e @ p.S[point] @ e + ep @ self.S_lqr @ ep)

    def choose(self, x8) -> Choice:
        """The image and time of least V, the position free (module doc)."""
        best = Choice(-1, -1, math.inf, 0.0, 0.0)
        x8 = np.asarray(x8, float)
        for cs, table, plan_of, sample, xr, M, Sv, vSv in self._groups:
            par = cs[:, :1] * x8[None, 0:4] + cs[:, 1:] * x8[None, 4:8]  # dirs x 4
            perp = -cs[:, 1:] * x8[None, 0:4] + cs[:, :1] * x8[None, 4:8]
            perp_v = np.einsum("ki,ij,kj->k", perp, self.M_lqr, perp)
            E = par[:, None, :] - xr[None, :, :]  # dirs x points x 4
            vals = np.einsum("kni,nij,knj->kn", E, M, E) + perp_v[:, None]
            k, n = np.unravel_index(int(np.argmin(vals)), vals.shape)
            if vals[k, n] < best.value:
                best = Choice(int(table[k, plan_of[n]]), int(sample[n]), float(vals[k, n]),
                              float(Sv[n] @ E[k, n] / vSv[n]),
                              float(self._Sv_lqr @ perp[k] / self._vSv_lqr))
        return best

    def command(self, image: int, point_time: float, x8, offset: float, perp_anchor: float):
        """[u_s, u_c] on the plan at its time ``point_time`` (interpolated)."""
        p = self.plans[self._image_plan[image]]
        j = min(int(point_time / GRID_DT), len(p.grid) - 2)
        w = min(max((point_time - p.grid[j]) / (p.grid[j + 1] - p.grid[j]), 0.0), 1.0)
        x_ref = (1 - w) * p.x_ref[j] + w * p.x_ref[j + 1]
        K = (1 - w) * p.K[j] + w * p.K[j + 1]
        u_ref = (1 - w) * p.u_ref[j] + w * p.u_ref[j + 1]
        par, perp = self.split(image, x8)
        u_par = u_ref - K @ (par - offset * V - x_ref)
        u_perp = -self.K_lqr @ (perp - perp_anchor * V)
        return self.join(image, u_par, u_perp)

    def lqr_command(self, x8, anchor):
        return (-self.K_lqr @ (x8[0:4] - anchor[0] * V),
                -self.K_lqr @ (x8[4:8] - anchor[1] * V))

    def point_time(self, image: int, point: int) -> float:
        """The plan time of a grid point of an image's plan."""
        return float(self.plans[self._image_plan[image]].grid[point])

    def point_at(self, image: int, t: float) -> int:
        p = self.plans[self._image_plan[image]]
        return min(int(round(t / GRID_DT)), len(p.grid) - 1)

    def duration(self, image: int) -> float:
        return self.plans[self._image_plan[image]].duration


# memory: [mode (-1 LQR, else the image), plan time at t = 0, offset, perp anchor,
#          anchor_s, anchor_c, free (1: the LQR's anchor follows the ball)]
_MODE, _T0, _OFF, _PERP, _AS, _AC, _FREE = range(7)


class LibraryController(LeafSystem):
    """A discrete system at the balance period: input "planar_state" (8),
    output "virtual_wheel_target" (3).  Its state: the held targets and the
    mode (LQR about an anchor, or a plan image with its start time and
    anchor); the episode's reset (the default context) starts in LQR mode
    about the origin.  ``timings`` (s per update) and ``switches`` (plan
    choices) are kept for ``stats``."""

    def __init__(self, config, policy: LibraryPolicy):
        super().__init__()
        self.policy = policy
        self._x = self.DeclareVectorInputPort("planar_state", 8)
        self._held = self.DeclareDiscreteState(3)
        init = np.zeros(7)
        init[_MODE] = -1.0
        self._mem = self.DeclareDiscreteState(init)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.controller.period, 0.0, self._update)
        self.DeclareStateOutputPort("virtual_wheel_target", self._held)
        self.timings: list[float] = []
        self.switches = 0
        # (t, mode, plan time, V of the active plan) per update, when ``keep_log``
        self.log: list[tuple] = []
        self.keep_log = False
        self.last_value = math.nan

    def step(self, t: float, x8, mem):
        """The command and the new memory (module doc); pure but for the counters."""
        pol = self.policy
        mem = mem.copy()
        mode = int(mem[_MODE])
        mode_was_plan = mode >= 0
        anchor = mem[[_AS, _AC]]
        value = math.nan
        if mode >= 0:
            tp = t - mem[_T0]
            if tp >= pol.duration(mode) or pol.lqr_free_value(x8) <= pol.lqr_level:
                mode, anchor = -1, pol.lqr_anchor(x8)
            else:
                value = pol.plan_value(mode, pol.point_at(mode, tp), x8, mem[_OFF], mem[_PERP])
                if value > pol.neighbourhood:
                    mode = self._choose(t, x8, mem, keep=(mode, value))
        elif pol.lqr_free_value(x8) > pol.lqr_exit_level:
            mode = self._choose(t, x8, mem, keep=None)
        self.last_value = value
        mem[_MODE] = mode
        if mode < 0:
            if mode_was_plan or mem[_FREE] > 0:
                # After a plan the LQR holds the ball where it is, not about a
                # fixed point: the state is in the body's heading frame, which
                # turns with the body's yaw, so a fixed anchor metres from the
                # origin would move as the body turns.
                anchor, mem[_FREE] = pol.lqr_anchor(x8), 1.0
            mem[_AS], mem[_AC] = anchor
            u = pol.lqr_command(x8, anchor)
        else:
            u = pol.command(mode, t - mem[_T0], x8, mem[_OFF], mem[_PERP])
        return np.array([u[0], u[1], 0.0]), mem

    def _choose(self, t, x8, mem, keep) -> int:
        pol = self.policy
        c = pol.choose(x8)
        if keep is not None and keep[1] <= c.value:
            return keep[0]
        self.switches += 1
        mem[_PERP], mem[_OFF] = c.perp_offset, c.offset
        mem[_T0] = t - pol.plans[pol._image_plan[c.image]].grid[c.point]
        return c.image

    def _update(self, context, state):
        start = time.perf_counter()
        x8 = self._x.Eval(context)
        mem = context.get_discrete_state(self._mem).get_value()
        u, mem = self.step(context.get_time(), x8, mem)
        state.get_mutable_discrete_state(self._held).set_value(u)
        state.get_mutable_discrete_state(self._mem).set_value(mem)
        self.timings.append(time.perf_counter() - start)
        if self.keep_log:
            self.log.append((context.get_time(), int(mem[_MODE]), context.get_time() - mem[_T0],
                             self.last_value))


@register
@dataclass
class Library(Controller):
    """Plans of ``plans`` (default: the shipped file), see the module doc."""

    name = "library"
    label = "plan library + TVLQR"
    summary = "a library of optimal recoveries, each tracked by a time-varying LQR"
    plans: str | None = None  # an npz file from ``ballbot library build``
    # The active plan is kept while its V is at most this (the TVLQR's
    # cost-to-go, in the units of the LQR's Q: nominal tracking from the
    # plans' tilts stays below about 4).
    neighbourhood: float = 6.0
    # The plain LQR near upright: its cost-to-go (the ball's position free)
    # below its value at rest at this tilt (the LQR alone recovers from ~10 deg).
    lqr_tilt_deg: float = 3.0
    # ... and keeps it until its cost-to-go exceeds its value at rest at this tilt.
    lqr_exit_tilt_deg: float = 8.0
    library: object = None  # a PlanLibrary in memory (tests), instead of the file

    def add_to(self, builder, config, sensed) -> ControllerPorts:
        lib = self.library if self.library is not None else load_library(self.plans, config)
        policy = LibraryPolicy(config, lib, self.neighbourhood, self.lqr_tilt_deg,
                               lqr_exit_tilt_deg=self.lqr_exit_tilt_deg)
        system = builder.AddNamedSystem("library", LibraryController(config, policy))
        builder.Connect(sensed.planar_state, system.GetInputPort("planar_state"))
        return ControllerPorts(virtual_target=system.get_output_port(0),
                               systems={"library": system})

    def reset(self, ports) -> None:
        system = ports.systems["library"]
        system.timings.clear()
        system.switches = 0
        system.log.clear()

    def stats(self, ports) -> dict:
        system = ports.systems["library"]
        ms = np.array(system.timings) * 1e3
        if ms.size == 0:
            return {"updates": 0, "switches": system.switches}
        return {"updates": int(ms.size), "switches": int(system.switches),
                "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
                "max_ms": float(ms.max())}
