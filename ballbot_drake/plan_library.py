"""The plans of the "library" controller (``controllers/library.py``): the
bound's trajectory optimisation from rest at a grid of tilts, in the distinct
directions of the robot's symmetry, saved as one file.

    ballbot library build --out PATH      (cli/library.py)

Each plan is ``bound.robust_check`` from beta at rest toward alpha, with the
drives' current limit times ``current_margin`` (a margin, so that the
feedback along the plan has authority left), the previous tilt's plan as the
first guess.  Per direction the tilts rise until one fails; the last failure
is retried half a step lower.  The time-varying LQR along each plan
(``controllers.library.tvlqr``) is computed here too and saved with it.

This module imports the bound (and so the controllers); the controller
imports only the file's reader, so the registry does not import the bound.
"""

import copy
import datetime
import time
from dataclasses import asdict, dataclass, field

from .bound import BoundResult, BoundSettings, robust_check, symmetric_alpha
from .controllers.library import (
    Plan,
    PlanLibrary,
    made_for,
    save_library,
    tvlqr,
)
from .params import Config


@dataclass
class LibrarySpec:
    """What ``build_library`` plans."""

    alphas_deg: list[float] = field(default_factory=lambda: [90.0, 105.0, 120.0, 135.0, 150.0])
    # The tilts: from beta_start by beta_step up to beta_max or the first failure.
    beta_start_deg: float = 6.0
    beta_step_deg: float = 1.0
    beta_max_deg: float = 20.0
    current_margin: float = 0.9  # the plans' current limit: motor.current_limit times this
    knots: int = 31
    max_step_s: float = 0.1


def plan_config(config: Config, margin: float) -> Config:
    """``config`` with the drives' current limit times ``margin`` (plans only)."""
    out = copy.deepcopy(config)
    out.motor.current_limit = config.motor.current_limit * margin
    return out


def as_guess(plan: Plan) -> BoundResult:
    """A plan as a first guess of ``robust_check``."""
    return BoundResult(plan.alpha_deg, plan.beta_deg, True, "", "", 0.0, plan.time,
                       plan.state, plan.torque)


def build_library(config: Config, spec: LibrarySpec | None = None, progress=print,
                  grid_dt: float | None = None, seed: PlanLibrary | None = None) -> PlanLibrary:
    """Plans for ``spec`` (default ``LibrarySpec()``) with their time-varying
    LQR; ``progress(line)`` per solve.  Each tilt starts from the last plan
    of its direction and the plan of the nearest tilt in the directions done
    before (and those of ``seed``): from the LQR's motion alone, the solver
    often fails at 9 deg toward 90 or 150 (with 0.9 of the current limit)."""
    spec = LibrarySpec() if spec is None else spec
    settings = BoundSettings(knots=spec.knots, max_step_s=spec.max_step_s,
                             refine_knots=False)
    cfg = plan_config(config, spec.current_margin)
    plans: list[Plan] = []
    others = [] if seed is None else [as_guess(p) for p in seed.plans]
    start = time.perf_counter()
    for alpha in spec.alphas_deg:
        if abs(symmetric_alpha(config, alpha) - alpha) > 1e-9:
            raise ValueError(f"alpha {alpha:g} is not in the distinct sector "
                             f"(its image there is {symmetric_alpha(config, alpha):g})")
        guess, beta, done = None, spec.beta_start_deg, []
        while beta <= spec.beta_max_deg + 1e-9:
            near = min(others, key=lambda g, b=beta: abs(g.beta_deg - b), default=None)
            r = _solve(cfg, alpha, beta, settings, (guess, near), progress)
            if not r.feasible:
                if guess is not None:  # the top: half a step below the failure
                    r = _solve(cfg, alpha, beta - 0.5 * spec.beta_step_deg, settings,
                               (guess, near), progress)
                    if r.feasible:
                        plans.append(Plan.from_bound(r))
                        done.append(r)
                break
            plans.append(Plan.from_bound(r))
            done.append(r)
            guess = r
            beta += spec.beta_step_deg
        others += done
    plan_s = time.perf_counter() - start
    t0 = time.perf_counter()
    for p in plans:
        p.attach_tvlqr(*tvlqr(config, p, grid_dt))
    tvlqr_s = time.perf_counter() - t0
    meta = {
        "made_for": made_for(config),
        "spec": asdict(spec),
        "settings": asdict(settings),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "plan_s": round(plan_s, 1),
        "tvlqr_s": round(tvlqr_s, 2),
    }
    if progress is not None:
        progress(f"{len(plans)} plans in {plan_s:.0f} s, their TVLQR in {tvlqr_s:.1f} s")
    return PlanLibrary(plans, meta)


def _solve(cfg, alpha, beta, settings, guesses, progress):
    t0 = time.perf_counter()
    r = robust_check(cfg, alpha, beta, settings, guesses)
    if progress is not None:
        progress(f"alpha {alpha:g} beta {beta:g}: "
                 f"{'ok' if r.feasible else 'failed (' + r.status + ')'} "
                 f"in {time.perf_counter() - t0:.1f} s")
    return r


def build_and_save(config: Config, out, spec: LibrarySpec | None = None,
                   progress=print, seed: PlanLibrary | None = None) -> PlanLibrary:
    """``build_library``, saved to ``out``; with ``seed`` (a library of the
    same model and margin), its plans are kept and extended."""
    lib = build_library(config, spec, progress, seed=seed)
    if seed is not None:
        lib = PlanLibrary(seed.plans + lib.plans, lib.meta | {
            "seeded_with": [[p.alpha_deg, p.beta_deg] for p in seed.plans],
            "seed_meta": {k: seed.meta.get(k) for k in ("date", "plan_s", "spec")}})
    save_library(lib, out)
    return lib


def top_tilts(lib: PlanLibrary) -> dict[float, float]:
    """The largest planned tilt per direction (deg)."""
    out: dict[float, float] = {}
    for p in lib.plans:
        out[p.alpha_deg] = max(out.get(p.alpha_deg, 0.0), p.beta_deg)
    return dict(sorted(out.items()))


__all__ = ["LibrarySpec", "build_and_save", "build_library", "plan_config", "top_tilts"]
