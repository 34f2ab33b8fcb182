"""The saved-policy file: a trained actor and what is needed to run it.

A policy file is a ``torch.save`` of a plain dict (tensors, lists, numbers,
strings only, so that ``torch.load(weights_only=True)`` reads it)::

    format             "ballbot-drake-policy"
    version            1
    obs_dim, act_dim   ints
    hidden_sizes       list of ints
    layer_norm         bool
    obs_clip           float or None
    action_low/high    lists of floats (the env's Box bounds)
    actor_state_dict   the Actor's tensors
    env_id             str or None
    metadata           dict (config, seed, steps, ... as plain values)
    residual_wedge_deg float or None, optional: the canonical wedge the
                       policy was trained in (``symmetry``); absent
                       or None: the robot's own frame
    residual_base      str, optional: the controller the residual was
                       trained on (``controller.residual_base``: "lqr",
                       "lqr_free" or "library"); absent: "lqr"

``load_policy(path)`` checks all of it and returns a ``Policy``; every problem
raises ``PolicyFileError`` (a ValueError) with one sentence.

``Policy.act(obs)`` is deterministic and returns float64 actions in the
env's units.  If the network produces a non-finite value the action is
returned as it is: the caller decides (``Policy.is_finite(action)``).

``save_policy`` writes one from an ``Actor`` (training writes its policy files
through it, ``training/policy_io.py``); ``atomic_write`` and its two
shorthands write any file so that a reader never sees a partial one.  This
module is the core's: it imports nothing of ``ballbot_drake.training``.
"""

import math
import os
import pickle
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

from ballbot_drake.actions import scale_action
from ballbot_drake.networks import Actor

FORMAT = "ballbot-drake-policy"
VERSION = 1
_KEYS = ("format", "version", "obs_dim", "act_dim", "hidden_sizes", "layer_norm", "obs_clip",
         "action_low", "action_high", "actor_state_dict", "env_id", "metadata")


class PolicyFileError(ValueError):
    """A policy file is missing, unreadable, or not what it should be."""


class Policy:
    """A loaded actor: ``act(obs)`` in the env's action units."""

    def __init__(self, actor: Actor, action_low, action_high, env_id=None, metadata=None,
                 residual_wedge_deg: float | None = None, residual_base: str = "lqr"):
        self.actor = actor.eval()
        self.obs_dim, self.act_dim = actor.obs_dim, actor.act_dim
        self.action_low = np.asarray(action_low, dtype=np.float64)
        self.action_high = np.asarray(action_high, dtype=np.float64)
        self.env_id = env_id
        self.metadata = metadata or {}
        # The frame it acts in, as it was trained (None: the robot's).
        self.residual_wedge_deg = residual_wedge_deg
        # The controller it was trained on top of (controller.residual_base).
        self.residual_base = residual_base

    def check_observation_size(self, n: int) -> None:
        if int(n) != self.obs_dim:
            raise PolicyFileError(
                f"policy expects observations of size {self.obs_dim}, got {int(n)}")

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action(s) for one observation (n,) or a batch (B, n)."""
        obs = np.asarray(obs, dtype=np.float32)
        self.check_observation_size(obs.shape[-1] if obs.ndim else 1)
        unit = self.actor(torch.from_numpy(obs)).numpy().astype(np.float64)
        return scale_action(unit, self.action_low, self.action_high)

    @staticmethod
    def is_finite(action: np.ndarray) -> bool:
        return bool(np.all(np.isfinite(action)))


_FROM_ENV = object()
RESIDUAL_BASES = ("lqr", "lqr_free", "library")  # params.ControllerParams.residual_base


def save_policy(path, actor, env, metadata: dict | None = None,
                residual_wedge_deg=_FROM_ENV, residual_base=_FROM_ENV) -> Path:
    """Writes ``actor`` (an ``Actor``, or an object that holds one as ``.actor``:
    a training algorithm) atomically to ``path``.

    ``env`` supplies the Box bounds and the id (``env.spec.id``); it may also
    be any object with ``action_space`` (and optionally ``spec``).
    ``residual_wedge_deg``: the canonical wedge the policy acts in (default:
    the env's ``config.controller.residual_wedge_deg`` where it has one);
    ``residual_base`` likewise (``controller.residual_base``, default "lqr").
    """
    config = getattr(getattr(env, "unwrapped", env), "config", None)
    if residual_wedge_deg is _FROM_ENV:
        residual_wedge_deg = getattr(getattr(config, "controller", None),
                                     "residual_wedge_deg", None)
    if residual_base is _FROM_ENV:
        residual_base = getattr(getattr(config, "controller", None), "residual_base", "lqr")
    if not isinstance(actor, Actor):
        actor = actor.actor
    space = env.action_space
    spec = getattr(env, "spec", None)
    data = {
        "format": FORMAT,
        "version": VERSION,
        "obs_dim": actor.obs_dim,
        "act_dim": actor.act_dim,
        "hidden_sizes": list(actor.hidden_sizes),
        "layer_norm": actor.layer_norm,
        "obs_clip": actor.obs_clip,
        "action_low": [float(v) for v in np.asarray(space.low).reshape(-1)],
        "action_high": [float(v) for v in np.asarray(space.high).reshape(-1)],
        "actor_state_dict": {k: v.detach().clone() for k, v in actor.state_dict().items()},
        "env_id": getattr(spec, "id", None),
        "metadata": dict(metadata or {}),
        "residual_wedge_deg": None if residual_wedge_deg is None else float(residual_wedge_deg),
        "residual_base": str(residual_base),
    }
    path = Path(path)
    atomic_torch_save(data, path)
    return path


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """``data`` to ``path``, atomically (see atomic_write)."""
    atomic_write(path, lambda f: f.write(data))


def atomic_torch_save(obj, path: Path) -> None:
    """torch.save, atomically (see atomic_write)."""
    atomic_write(path, lambda f: torch.save(obj, f))


def atomic_write(path: Path, write) -> None:
    """Calls ``write(file)`` on a temporary file beside ``path``, flushes and
    fsyncs it, then renames it over ``path``: readers see the old file or the
    new one, never a partial one; on failure the temporary file is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp made it 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def load_policy(path) -> Policy:
    """Reads and checks a policy file; raises PolicyFileError on any problem."""
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"policy file not found: {path}")
    try:
        with warnings.catch_warnings():  # torch's notes on a foreign pickle's protocol
            warnings.simplefilter("ignore", UserWarning)
            data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        # torch's own message is about its loader's options (and read in one
        # line, advises weights_only=False: unsafe, and no help for a file
        # that is not a checkpoint at all); name the error, not the advice.
        why = type(err).__name__
        if isinstance(err, pickle.UnpicklingError) or "Weights only load failed" in str(err):
            why = "not a PyTorch file of plain tensors and values"
        elif isinstance(err, (EOFError, RuntimeError)):
            why = f"truncated, or not a PyTorch file: {type(err).__name__}"
        raise PolicyFileError(
            f"{path} is not a readable policy file ({why}; policies are written by "
            "`ballbot train`)") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise PolicyFileError(f"{path} is not a ballbot-drake policy file (no format "
                              f"'{FORMAT}')")
    missing = [k for k in _KEYS if k not in data]
    if missing:
        raise PolicyFileError(f"{path} lacks the key(s) {', '.join(missing)}")
    if data["version"] != VERSION:
        raise PolicyFileError(f"{path} has policy format version {data['version']!r}; "
                              f"this code reads version {VERSION}")

    def bad(what: str) -> PolicyFileError:
        return PolicyFileError(f"{path}: {what}")

    obs_dim, act_dim = data["obs_dim"], data["act_dim"]
    for name, value in (("obs_dim", obs_dim), ("act_dim", act_dim)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise bad(f"'{name}' must be a positive integer, got {value!r}")
    hidden = data["hidden_sizes"]
    if not (isinstance(hidden, (list, tuple)) and hidden
            and all(isinstance(n, int) and n >= 1 for n in hidden)):
        raise bad(f"'hidden_sizes' must be a list of positive integers, got {hidden!r}")
    if not isinstance(data["layer_norm"], bool):
        raise bad(f"'layer_norm' must be true or false, got {data['layer_norm']!r}")
    obs_clip = data["obs_clip"]
    if obs_clip is not None and not (isinstance(obs_clip, (int, float)) and obs_clip > 0):
        raise bad(f"'obs_clip' must be None or a positive number, got {obs_clip!r}")
    bounds = {}
    for name in ("action_low", "action_high"):
        value = data[name]
        if not (isinstance(value, (list, tuple)) and len(value) == act_dim
                and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
            raise bad(f"'{name}' must list {act_dim} finite numbers, got {value!r}")
        bounds[name] = value
    if not all(h > lo for lo, h in zip(bounds["action_low"], bounds["action_high"])):
        raise bad("'action_high' must exceed 'action_low' in every component")
    if not isinstance(data["metadata"], dict):
        raise bad("'metadata' must be a dict")
    wedge = data.get("residual_wedge_deg")
    if wedge is not None and not (isinstance(wedge, (int, float)) and not isinstance(wedge, bool)
                                  and math.isfinite(wedge)):
        raise bad(f"'residual_wedge_deg' must be None or a finite number, got {wedge!r}")
    base = data.get("residual_base", "lqr")
    if base not in RESIDUAL_BASES:
        raise bad(f"'residual_base' must be one of {RESIDUAL_BASES}, got {base!r}")
    state = data["actor_state_dict"]
    if not isinstance(state, dict):
        raise bad("'actor_state_dict' must be a dict of tensors")

    actor = Actor(obs_dim, act_dim, hidden, data["layer_norm"], obs_clip, final_layer_init=None)
    expected = actor.state_dict()
    if set(state) != set(expected):
        raise bad("the actor's weights do not match its declared architecture (different "
                  "tensor names)")
    for name, tensor in expected.items():
        value = state[name]
        if not isinstance(value, torch.Tensor) or value.shape != tensor.shape:
            shape = tuple(value.shape) if isinstance(value, torch.Tensor) else type(value)
            raise bad(f"the actor's weights do not match its declared architecture "
                      f"('{name}' has shape {shape}, expected {tuple(tensor.shape)})")
    actor.load_state_dict(state)
    return Policy(actor, bounds["action_low"], bounds["action_high"], data["env_id"],
                  data["metadata"], None if wedge is None else float(wedge), base)
