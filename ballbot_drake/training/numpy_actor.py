"""The actor's forward pass in NumPy, for acting in the env's process.

``train.async_env`` runs the simulation in a child process that computes each
action itself (``remote_env``).  There, right after a simulation step, with
the caches cold, torch's forward pass of the 64 x 64 actor took 0.19 ms and
this one under 0.1 ms, out of about 3 ms a step (and acting needs no
torch).  ``ddpg.numpy_actor`` makes one from an ``Actor``; they agree to
float32 rounding (tests/test_ddpg.py).
"""

import numpy as np


def scale_action(unit_action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """[-1, 1] -> [low, high]."""
    return low + 0.5 * (np.asarray(unit_action) + 1.0) * (high - low)


class NumpyActor:
    """tanh(W_out h + b_out), h from hidden layers Linear -> [LayerNorm] -> ReLU,
    on the observation clipped to [-obs_clip, obs_clip]; float32 like torch."""

    def __init__(self, hidden: list[tuple], out: tuple, obs_clip: float | None):
        """``hidden``: (W, b, gain, offset, eps) per layer, gain = None without
        layer norm; ``out``: (W, b)."""
        self.hidden = [(np.asarray(w, np.float32), np.asarray(b, np.float32),
                        None if g is None else np.asarray(g, np.float32),
                        None if c is None else np.asarray(c, np.float32), float(eps))
                       for w, b, g, c, eps in hidden]
        self.out = tuple(np.asarray(a, np.float32) for a in out)
        self.obs_clip = obs_clip

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The normalised action (float64) for one observation."""
        x = np.asarray(obs, dtype=np.float32)
        if self.obs_clip is not None:
            x = np.clip(x, np.float32(-self.obs_clip), np.float32(self.obs_clip))
        for w, b, gain, offset, eps in self.hidden:
            x = w @ x + b
            if gain is not None:
                centred = x - x.mean()
                x = centred / np.sqrt((centred * centred).mean() + np.float32(eps)) * gain + offset
            x = np.maximum(x, np.float32(0.0))
        w, b = self.out
        return np.tanh(w @ x + b).astype(np.float64)

    def act_unit(self, obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """As ``DDPG.act_unit``: the action plus the noise, clipped to [-1, 1]."""
        action = self(obs)
        return action if noise is None else np.clip(action + noise, -1.0, 1.0)
