"""The actor's forward pass in NumPy, for acting in the env's process.

``train.async_env`` runs the simulation in a child process that computes each
action itself (``remote_env``).  There, right after a simulation step, with
the caches cold, this forward pass is faster than torch's for the paper's
small actor (docs/training.md, "Speed options"), and acting needs no torch.
``numpy_actor`` makes one from an ``Actor``; they agree to float32 rounding
(tests/test_ddpg.py).

NumPy only: the env's process imports this module (and not torch).
"""

import numpy as np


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
        """As ``OffPolicyAlgorithm.act_unit``: the action plus the noise, clipped
        to [-1, 1]."""
        action = self(obs)
        return action if noise is None else np.clip(action + noise, -1.0, 1.0)


def numpy_actor(actor) -> NumpyActor:
    """A NumPy copy of an ``Actor`` (``ballbot_drake.networks``), to act in
    another process (see remote_env)."""
    def array(tensor):
        return tensor.detach().numpy().copy()

    hidden = []
    for linear, norm in zip(actor.body.linears, actor.body.norms):
        if actor.layer_norm:
            hidden.append((array(linear.weight), array(linear.bias), array(norm.weight),
                           array(norm.bias), norm.eps))
        else:
            hidden.append((array(linear.weight), array(linear.bias), None, None, 0.0))
    return NumpyActor(hidden, (array(actor.out.weight), array(actor.out.bias)), actor.obs_clip)
