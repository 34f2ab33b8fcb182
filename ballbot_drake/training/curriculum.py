"""Initial tilts at the current policy's recovery edge, per direction: the
config's ``curriculum`` section (``CurriculumConfig``), for the Ballbot envs.

The directions are binned by the alphas of the loop's evaluation set (the
env's ``eval_reset_options``: gym.eval_alphas_deg x gym.eval_betas_deg).
Each scheduled evaluation (``update``: the loop's deterministic evaluation
at step 0 and every ``eval_every`` steps; not the extra one at a run's end)
sets each bin's edge from that evaluation's verdicts (a map's: not fallen
and upright at the end), as a map's summary reads its edge: midway between
the largest beta recovered with every smaller beta of the bin recovered too
and the next evaluated beta, the smallest not recovered
(``edge_from_outcomes``).

Episode k's start (``reset_options``) comes from its own random stream,
``SeedSequence(seed, spawn_key=(3, k))`` (the replay buffer's, the noise's
and the env workers' episodes' are the first three children), so it is the
same whichever loop or worker runs the episode: alpha uniform in [0, 360),
beta uniform in [edge - w, edge + w] of alpha's bin (the nearest evaluated
alpha, on the circle), clipped to ``beta_range_deg``; with probability
``base_fraction`` the env's own draw instead (no options).

The edges are the only state (``state_dict``): the checkpoint keeps them, so
a resumed run draws the starts an uninterrupted one draws.
"""

import math

import numpy as np

from ballbot_drake.training.errors import TrainingError

CURRICULUM_STREAM = 3  # the SeedSequence child of the episodes' start draws


def edge_from_outcomes(betas_recovered: list[tuple[float, bool]], half_width: float,
                       low: float, high: float) -> float:
    """A bin's edge from one evaluation's (beta, recovered) pairs: midway
    between the largest beta of the recovered run from the smallest up and
    the next evaluated beta; every one recovered: the largest + half_width;
    none: the smallest - half_width; clipped to [low, high]."""
    ordered = sorted(betas_recovered)
    k = 0
    while k < len(ordered) and ordered[k][1]:
        k += 1
    if k == 0:
        edge = ordered[0][0] - half_width
    elif k == len(ordered):
        edge = ordered[-1][0] + half_width
    else:
        edge = 0.5 * (ordered[k - 1][0] + ordered[k][0])
    return float(min(max(edge, low), high))


def _circular_distance(a: float, b: float) -> float:
    d = (a - b) % 360.0
    return min(d, 360.0 - d)


class Curriculum:
    """The edges per direction bin, their updates and the draws (module doc)."""

    def __init__(self, config, eval_set: list, seed: int):
        """``config``: a ``CurriculumConfig``; ``eval_set``: the loop's
        evaluation episodes, (seed, options) pairs with alpha_deg and beta_deg;
        ``seed``: the run's."""
        if not config.enabled:
            raise ValueError("a Curriculum needs curriculum.enabled")
        options = [o for _, o in eval_set]
        if not options or any(not o or "alpha_deg" not in o or "beta_deg" not in o
                              for o in options):
            raise TrainingError("curriculum: the evaluation set has no tilts (alpha_deg, "
                                "beta_deg) to bin the directions by: the env must provide "
                                "eval_reset_options")
        self.config = config
        self.seed = int(seed)
        self.alphas = sorted({float(o["alpha_deg"]) % 360.0 for o in options})
        lo, hi = config.beta_range_deg
        edge = min(max(float(config.initial_edge_deg), lo), hi)
        self.edges = [edge] * len(self.alphas)
        self.updates = 0  # evaluations taken in

    # ---- the edge ---------------------------------------------------------

    def bin_of(self, alpha_deg: float) -> int:
        """The index of the evaluated alpha nearest ``alpha_deg`` (the first of a tie)."""
        distances = [_circular_distance(alpha_deg, a) for a in self.alphas]
        return int(np.argmin(distances))

    def update(self, outcomes: list[tuple[dict, bool]]) -> None:
        """One evaluation's (reset options, recovered) per episode: new edges
        for the bins it evaluated."""
        by_bin: dict[int, list[tuple[float, bool]]] = {}
        for options, recovered in outcomes:
            b = self.bin_of(float(options["alpha_deg"]) % 360.0)
            by_bin.setdefault(b, []).append((float(options["beta_deg"]), bool(recovered)))
        lo, hi = self.config.beta_range_deg
        for b, pairs in by_bin.items():
            self.edges[b] = edge_from_outcomes(pairs, self.config.half_width_deg, lo, hi)
        self.updates += 1

    # ---- the draws ----------------------------------------------------------

    def reset_options(self, episode: int) -> dict | None:
        """Episode ``episode``'s start: {"alpha_deg", "beta_deg"}, or None for
        the env's own draw (``base_fraction``)."""
        c = self.config
        rng = np.random.default_rng(
            np.random.SeedSequence(self.seed, spawn_key=(CURRICULUM_STREAM, int(episode))))
        base, alpha, u = rng.random(), rng.uniform(0.0, 360.0), rng.uniform(-1.0, 1.0)
        if base < c.base_fraction:
            return None
        lo, hi = c.beta_range_deg
        beta = self.edges[self.bin_of(alpha)] + c.half_width_deg * u
        return {"alpha_deg": float(alpha), "beta_deg": float(min(max(beta, lo), hi))}

    # ---- the checkpoint -------------------------------------------------------

    def state_dict(self) -> dict:
        return {"alphas": list(self.alphas), "edges": list(self.edges), "updates": self.updates}

    def load_state_dict(self, state: dict | None) -> None:
        """The checkpoint's state; None (a checkpoint from a run without the
        curriculum) keeps the initial edges."""
        if state is None:
            return
        if [float(a) for a in state["alphas"]] != self.alphas:
            raise TrainingError(f"--resume: the curriculum's directions {state['alphas']} in "
                                f"the checkpoint differ from the evaluation set's {self.alphas}")
        self.edges = [float(e) for e in state["edges"]]
        self.updates = int(state["updates"])

    def summary(self) -> str:
        return ", ".join(f"{a:g}: {e:.1f}" for a, e in zip(self.alphas, self.edges))


def mean_edge(curriculum: Curriculum | None) -> float:
    """The mean edge (deg), for the logs; NaN without a curriculum."""
    return math.nan if curriculum is None else float(np.mean(curriculum.edges))
