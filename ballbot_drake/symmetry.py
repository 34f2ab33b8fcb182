"""The robot's symmetry, and a residual that acts in one canonical wedge.

Three wheels 120 degrees apart give the robot the dihedral group D3: turns
by 0, 120 and 240 degrees and the mirrors through each wheel's direction.
The model is exactly symmetric under it (the ball's mesh is turned to
match, docs/time_step.md), so a recovery toward alpha and its image under
any element are the same motion, moved.

A trained policy need not be: nothing makes it act alike in directions the
robot cannot tell apart.  ``CanonicalFrame`` makes it so by construction
(canonicalisation): the mirror lines cut the plane into six 60-degree
wedges, and the group maps each onto each.  Before the policy acts, its
observation is moved by the one element G that brings the tilt into the
chosen wedge; the policy's action (a horizontal vector, the direction the
residual rolls the ball) is moved back by G^T.  The residual then acts
everywhere as it does in that wedge, and the compound controller has the
robot's symmetry exactly.

At a mirror line the choice of G switches, and a trained network's action
jumps there: on the line, its action and its mirror image are both
"the" action.  Toward a wheel the recovery runs along such a line, and the
residual chattered across it (each side's action pushed the tilt over to
the other), an edge that moved with the plant step (docs/time_step.md).
``blend_deg`` > 0 makes the residual continuous there: within that angle
of the wedge's edge, the action is blended with the mirror image of the
network's action for the mirrored observation, half and half on the line
(where it is then mirror-symmetric, as the LQR's is), fading smoothly to
the network's own action ``blend_deg`` inside.  The mirrored observation
lies up to ``blend_deg`` outside the wedge the network learned.  The
residual is held for a period (20 ms) and gated to zero near upright
(``residual_gate``), where the tilt's direction means nothing.
"""

import math

import numpy as np

__all__ = ["CanonicalFrame", "direction_orbit", "is_wedge_centre", "move_observation",
           "symmetry_matrices", "three_wheels_120_apart", "wedge_centres_deg"]


def plant_symmetry_refusal(config) -> str | None:
    """Why the plant of ``config`` (a ``params.Config``) need not have the
    group (None: it has it): the wheels must be three 120 degrees apart and
    the ball's contact mesh turned to match them (or point contact)."""
    azimuths = list(config.robot.wheel_azimuths_deg)
    if not three_wheels_120_apart(azimuths):
        return f"the wheels are not three 120 deg apart ({azimuths})"
    contact = config.contact
    # The project's icosphere (ball_mesh.py) is built with the symmetry;
    # Drake's sphere mesh has it once turned (ball_mesh_diagonal_up).
    if contact.ball_floor_contact == "compliant_floor" or (
            contact.ball_floor_contact == "compliant_ball" and contact.ball_mesh == "drake"
            and not contact.ball_mesh_diagonal_up):
        return ("the ball's contact mesh does not have the robot's symmetry (it has with "
                "ball_floor_contact compliant_ball and contact.ball_mesh icosphere, or "
                "ball_mesh drake with contact.ball_mesh_diagonal_up; or point)")
    return None


def three_wheels_120_apart(wheel_azimuths_deg) -> bool:
    """Whether the wheels are three, 120 degrees apart (to 1e-6 deg): the
    layout whose symmetry the functions here assume."""
    azimuths = list(wheel_azimuths_deg)
    gaps = sorted((a - azimuths[0]) % 360.0 for a in azimuths)
    return len(azimuths) == 3 and max(abs(g - 120.0 * i) for i, g in enumerate(gaps)) < 1e-6


def symmetry_matrices(wheel_azimuths_deg) -> list[np.ndarray]:
    """The dihedral group of three wheels 120 degrees apart, as 2x2 matrices
    acting on horizontal vectors: rotations by 0, 120, 240 degrees and the
    mirrors through each wheel's direction."""
    mats = []
    for k in range(3):
        a = 2 * math.pi * k / 3
        mats.append(np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]))
    mats.extend(_mirror(az) for az in wheel_azimuths_deg)
    return mats


def direction_orbit(alpha_deg: float, wheel_azimuths_deg) -> list[float]:
    """The tilt directions (deg, in [0, 360), sorted, no repeats) the group
    maps ``alpha_deg`` onto: turns by 120 and 240 degrees and the mirrors
    through each wheel's direction (alpha -> 2 * wheel - alpha).  Three of
    them on a mirror line, six elsewhere."""
    images = [alpha_deg + 120.0 * k for k in range(3)]
    images += [2.0 * w - alpha_deg for w in wheel_azimuths_deg]
    out: list[float] = []
    for a in images:
        a = round(a % 360.0, 9) % 360.0
        if not any(abs((a - b + 180.0) % 360.0 - 180.0) < 1e-6 for b in out):
            out.append(a)
    return sorted(out)


def move_observation(observation: np.ndarray, G: np.ndarray) -> np.ndarray:
    """An estimator observation [tilt (2), tilt rate (2), z, ball velocity
    (2)] (physical units, one row or N x 7) of the robot moved by G: the
    tilt vector, its rate and the ball's velocity are horizontal vectors and
    move by G; the height is invariant."""
    x = np.asarray(observation, dtype=float)
    out = np.empty_like(x)
    out[..., 0:2] = x[..., 0:2] @ G.T
    out[..., 2:4] = x[..., 2:4] @ G.T
    out[..., 4] = x[..., 4]
    out[..., 5:7] = x[..., 5:7] @ G.T
    return out


def mirror_line_directions_deg(wheel_azimuths_deg) -> list[float]:
    """The six directions on the mirror lines (deg, in [0, 360), sorted):
    toward each wheel and away from it."""
    return sorted({(a + s) % 360.0 for a in wheel_azimuths_deg for s in (0.0, 180.0)})


def wedge_centres_deg(wheel_azimuths_deg) -> list[float]:
    """The six wedges' centre directions (deg, in [0, 360)): halfway between
    neighbouring mirror lines."""
    lines = mirror_line_directions_deg(wheel_azimuths_deg)
    return sorted(((lo + hi) / 2.0) % 360.0
                  for lo, hi in zip(lines, lines[1:] + [lines[0] + 360.0]))


def is_wedge_centre(wheel_azimuths_deg, centre_deg: float) -> bool:
    """Whether ``centre_deg`` is one of ``wedge_centres_deg`` (mod 360)."""
    return any(abs((centre_deg - c + 180.0) % 360.0 - 180.0) < 1e-9
               for c in wedge_centres_deg(wheel_azimuths_deg))


class CanonicalFrame:
    """``element(observation)`` -> G: the group element that moves the
    observation's tilt into the wedge centred on ``centre_deg`` (which must
    be one of ``wedge_centres_deg``); identity when the tilt is zero.
    ``observation(obs)`` and ``action(G, a)`` move in and back;
    ``act(actor, obs)`` does both around an actor, blending its action
    across the wedge's edges within ``blend_deg`` (0: no blend)."""

    def __init__(self, wheel_azimuths_deg, centre_deg: float, blend_deg: float = 0.0):
        if not is_wedge_centre(wheel_azimuths_deg, centre_deg):
            centres = wedge_centres_deg(wheel_azimuths_deg)
            raise ValueError(f"the canonical wedge's centre must be one of "
                             f"{', '.join(f'{c:g}' for c in centres)} deg (halfway between "
                             f"the wheels' mirror lines), got {centre_deg:g}")
        if not 0.0 <= blend_deg <= 30.0:
            raise ValueError(f"the blend across the wedge's edges must lie in [0, 30] deg "
                             f"(half the wedge), got {blend_deg:g}")
        self.centre_deg = float(centre_deg)
        self.blend_deg = float(blend_deg)
        # The wedge's edges, mirror lines 30 deg either side of its centre.
        self._edge_mirrors = {side: _mirror(centre_deg + side * 30.0) for side in (-1, 1)}
        self.mats = symmetry_matrices(wheel_azimuths_deg)
        c = math.radians(centre_deg)
        self._towards = np.array([math.cos(c), math.sin(c)])
        # Row k: u_c^T G_k, so that (rows @ t)[k] = u_c . (G_k t).
        self._rows = np.array([self._towards @ G for G in self.mats])

    @property
    def edge_mirrors(self) -> tuple[np.ndarray, np.ndarray]:
        """The mirrors of the wedge's edges: (the one below the centre, the one
        above), as 2 x 2 matrices on horizontal vectors."""
        return self._edge_mirrors[-1], self._edge_mirrors[1]

    def element(self, observation) -> np.ndarray:
        tilt = np.asarray(observation[0:2], dtype=float)
        if not np.any(tilt):
            return self.mats[0]
        return self.mats[int(np.argmax(self._rows @ tilt))]

    def observation(self, observation) -> tuple[np.ndarray, np.ndarray]:
        """(G, the observation moved by G)."""
        G = self.element(observation)
        return G, move_observation(observation, G)

    @staticmethod
    def action(G: np.ndarray, action) -> np.ndarray:
        """An action given in the canonical frame, moved back to the robot's."""
        return G.T @ np.asarray(action, dtype=float)

    def edge_weights(self, canonical_tilts) -> tuple[np.ndarray, np.ndarray]:
        """(w, above) for tilts in the wedge (N x 2, any common scale): the
        weight of the mirrored action, 1/2 on the edge, (1 - x)^2 (1 + 2x) / 2
        at x = distance / ``blend_deg`` inside, 0 from there on (and for a
        zero tilt); whether the nearer edge is the one above the centre
        (``edge_mirrors``)."""
        t = np.asarray(canonical_tilts, dtype=float).reshape(-1, 2)
        offset = (np.degrees(np.arctan2(t[:, 1], t[:, 0])) - self.centre_deg + 180.0) \
            % 360.0 - 180.0
        if self.blend_deg <= 0.0:
            return np.zeros(len(t)), offset >= 0
        x = np.maximum(30.0 - np.abs(offset), 0.0) / self.blend_deg
        w = np.where(x < 1.0, 0.5 * (1.0 - x) ** 2 * (1.0 + 2.0 * x), 0.0)
        return np.where(np.any(t != 0, axis=1), w, 0.0), offset >= 0

    def edge_blend(self, canonical_observation) -> tuple[float, np.ndarray | None]:
        """(w, M) for an observation in the wedge: the weight of the mirrored
        action (``edge_weights``) and M, the mirror of the nearer edge (None
        when w is 0)."""
        w, above = self.edge_weights(np.asarray(canonical_observation)[0:2])
        if w[0] <= 0.0:
            return 0.0, None
        return float(w[0]), self._edge_mirrors[1 if above[0] else -1]

    def act(self, actor, observation) -> np.ndarray:
        """The residual in the robot's frame for a robot-frame observation:
        ``actor`` maps an observation in the canonical frame to an action
        there; blended across the wedge's edges (``blend_deg``)."""
        G, moved = self.observation(observation)
        action = np.asarray(actor(moved), dtype=float)
        w, M = self.edge_blend(moved)
        if w > 0.0:
            mirrored = M @ np.asarray(actor(move_observation(moved, M)), dtype=float)
            action = (1.0 - w) * action + w * mirrored
        return self.action(G, action)


def _mirror(line_deg: float) -> np.ndarray:
    """The reflection of horizontal vectors in the line at ``line_deg``."""
    d = 2.0 * math.radians(line_deg)
    return np.array([[math.cos(d), math.sin(d)], [math.sin(d), -math.cos(d)]])
