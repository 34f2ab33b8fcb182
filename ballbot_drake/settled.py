"""When a recovery's outcome is known: a region of attraction of the LQR.

A recovered episode need not run its full length once the robot is so near
upright, so slowly, that the balance LQR brings it to rest from there.  The
region is a sublevel set of the LQR's cost-to-go, both planes together,

    V = x_s' S x_s + x_c' S x_c <= level,   x = [theta, phi, theta', phi'],

S the Riccati solution of the design (``control.lqr``; the two planes are
the same design).  Its level is set by ``episode.settled_tilt_deg``: the
largest inclination in the set, sqrt(level c' S^-1 c) with c = [1, 1, 0, 0]
(the tilt theta + phi), which also bounds beta = |(tilt_s, tilt_c)|.

Why it holds (docs/time_step.md#episodes-that-stop-when-their-outcome-is-known):

- ``certified_level``: Drake's ``RegionOfAttraction`` (a sums-of-squares
  program) on the design model closed with the LQR, its dynamics expanded
  to third order about upright, certifies a level of V (inclinations up to
  9.3 deg for the default robot); the stop's level is a fifth of it (4 deg),
  which leaves room for the 3-D plant, the 10 ms hold, the third-order
  model and, for the compound controller, its residual;
- inside the set the LQR's command (at most 1.4 rad/s) stays far below
  the drives' limits (44 rad/s), so their saturation plays no part;
- the 3-D robot started from rest on the set's boundary stays inside the
  certified set and comes to rest, and episodes near the recovery edges
  end as their full-length runs do (tests/test_settled.py); on whole grids
  ``benchmarks/settled_episodes.py`` compares every cell.

Only for the nominal robot: with ``truth`` perturbed (a delay, noise, other
masses) the certificate says nothing, and ``settled_region`` gives None.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.solvers import ScsSolver, SolverOptions
from pydrake.symbolic import MakeVectorContinuousVariable, TaylorExpand
from pydrake.systems.analysis import RegionOfAttraction, RegionOfAttractionOptions
from pydrake.systems.framework import DiagramBuilder_
from pydrake.systems.primitives import MatrixGain_, SymbolicVectorSystem

from .control.lqr import build_design_model, design_lqr
from .params import Config, dump_config, truth_config

TILT_ROW = np.array([1.0, 1.0, 0.0, 0.0])  # the plane's tilt: theta + phi


@dataclass(frozen=True)
class SettledRegion:
    """{x : V(x) <= level}; ``contains(planar_state)``."""

    S: np.ndarray  # 4 x 4
    level: float

    def value(self, planar_state) -> float:
        """V of the planar state (8: sagittal, then coronal)."""
        x = np.asarray(planar_state, dtype=float)
        return float(x[0:4] @ self.S @ x[0:4] + x[4:8] @ self.S @ x[4:8])

    def contains(self, planar_state) -> bool:
        return self.value(planar_state) <= self.level

    @property
    def max_tilt_deg(self) -> float:
        """The largest inclination within the set."""
        return math.degrees(max_tilt(self.S, self.level))


def max_tilt(S: np.ndarray, level: float) -> float:
    """max |c' x| over x' S x <= level, c = ``TILT_ROW`` (rad): also the
    largest |(c' x_s, c' x_c)| over x_s' S x_s + x_c' S x_c <= level."""
    return math.sqrt(level * float(TILT_ROW @ np.linalg.solve(S, TILT_ROW)))


def level_for_tilt(S: np.ndarray, tilt_deg: float) -> float:
    """The level whose set reaches ``tilt_deg`` of inclination at most."""
    return math.radians(tilt_deg) ** 2 / float(TILT_ROW @ np.linalg.solve(S, TILT_ROW))


def nominal_truth(config: Config) -> bool:
    """Whether the simulated robot is the model (no factor, noise, delay or push)."""
    t = config.truth
    return (truth_config(config) is config
            and not any((t.tilt_noise_deg, t.rate_noise_deg_s, t.velocity_noise,
                         t.wheel_speed_noise, t.delay_steps, t.push_impulse)))


def settled_region(config: Config) -> SettledRegion | None:
    """The region where ``config``'s episodes may stop as recovered, or None
    (``episode.settled_tilt_deg`` 0, or the robot perturbed)."""
    if config.episode.settled_tilt_deg <= 0 or not nominal_truth(config):
        return None
    return _region(dump_config(config))


@lru_cache(maxsize=16)
def _region(config_yaml: str) -> SettledRegion:
    config = yaml_load_typed(schema=Config, data=config_yaml)
    S = design_lqr(config).S
    return SettledRegion(S, level_for_tilt(S, config.episode.settled_tilt_deg))


def certified_level(config: Config) -> float:
    """The level of V = x' S x that ``RegionOfAttraction`` certifies for the
    design model closed with the LQR (continuous time, no drive limits), its
    dynamics expanded to third order about upright.

    Solved by SCS at a tolerance of 1e-7 (3 s): one 69 x 69 Gram matrix,
    which Drake's default interior-point solver (Clarabel) factors densely
    at about 3.7 s an iteration (34 s); both give the level 0.70650244 for
    the default robot, within 2e-8 of each other (2026-12-22)."""
    design = design_lqr(config)
    model, _, _ = build_design_model(config)
    builder = DiagramBuilder_[float]()
    plant = builder.AddSystem(model)
    gain = builder.AddSystem(MatrixGain_[float](-design.K))
    builder.Connect(plant.get_output_port(0), gain.get_input_port(0))
    builder.Connect(gain.get_output_port(0), plant.get_input_port(0))
    closed = builder.Build().ToSymbolic()
    context = closed.CreateDefaultContext()
    x = MakeVectorContinuousVariable(4, "x")
    context.SetContinuousState(x)
    f = closed.EvalTimeDerivatives(context).CopyToVector()
    upright = {xi: 0.0 for xi in x}
    cubic = SymbolicVectorSystem(state=x, dynamics=[TaylorExpand(fi, upright, 3) for fi in f])
    options = RegionOfAttractionOptions()
    S = design.S
    candidate = sum(x[i] * (S[i, j] * x[j]) for i in range(4) for j in range(4))
    options.lyapunov_candidate = candidate
    options.state_variables = x
    options.solver_id = ScsSolver.id()
    solver_options = SolverOptions()
    for tolerance in ("eps_abs", "eps_rel"):
        solver_options.SetOption(ScsSolver.id(), tolerance, 1e-7)
    options.solver_options = solver_options
    V = RegionOfAttraction(cubic, cubic.CreateDefaultContext(), options)
    # V = candidate / level: read the level off one state.
    probe = {xi: v for xi, v in zip(x, (0.0, 0.01, 0.0, 0.0))}
    return float(candidate.Evaluate(probe) / V.Evaluate(probe))
