"""The actor as the compound controller applies it in a canonical wedge,
for ``ddpg.wedge_blend`` (``training.ballbot.wedge_frame`` gives the frame).

Apart from ``training.ballbot`` because it needs torch, which the env
processes of a training run (``workers``, ``remote_env``) do without.
"""

import numpy as np
import torch
from torch import nn


def applied_actor(actor: nn.Module, wedge_blend: bool, frame) -> nn.Module:
    """The actor as the diagram applies it: blended across the wedge's edges
    (``wedge_blend`` on, with a canonical frame whose blend is not 0), or
    itself (in the robot's frame, with the blend at 0, or the option off)."""
    if wedge_blend and frame is not None and frame.blend_deg > 0.0:
        return WedgeBlendedActor(actor, frame)
    return actor


class WedgeBlendedActor(nn.Module):
    """The actor as the compound controller applies it in a canonical wedge
    (``symmetry.CanonicalFrame.act``), for ``ddpg.wedge_blend``:
    within the frame's ``blend_deg`` of the wedge's edge the action is
    blended with the mirror image of the action at the mirrored observation,
    by the frame's own weights (``CanonicalFrame.edge_weights``; they depend
    on the observation only).  Observations are the env's normalised ones;
    the tilt, tilt-rate and ball-velocity pairs share a scale each, so the
    mirrors act on them as on physical vectors.  Gradients flow through both
    evaluations of the actor."""

    PAIRS = (slice(0, 2), slice(2, 4), slice(5, 7))  # horizontal vectors

    def __init__(self, actor: nn.Module, frame):
        super().__init__()
        self.actor, self.frame = actor, frame
        below, above = (torch.as_tensor(np.asarray(M), dtype=torch.float32)
                        for M in frame.edge_mirrors)
        self.register_buffer("mirror_below", below)
        self.register_buffer("mirror_above", above)

    def _mirror_obs(self, obs, M):  # obs (B, 7), M (B, 2, 2)
        out = obs.clone()
        for pair in self.PAIRS:
            out[:, pair] = torch.einsum("bij,bj->bi", M, obs[:, pair])
        return out

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        single = obs.dim() == 1
        o = obs.reshape(1, -1) if single else obs
        action = self.actor(o)
        w, above = self.frame.edge_weights(o[:, 0:2].detach().numpy())
        if np.any(w > 0.0):
            w = torch.as_tensor(w, dtype=o.dtype)
            M = torch.where(torch.as_tensor(above)[:, None, None], self.mirror_above,
                            self.mirror_below)
            mirrored = torch.einsum("bij,bj->bi", M, self.actor(self._mirror_obs(o, M)))
            action = (1.0 - w)[:, None] * action + w[:, None] * mirrored
        return action[0] if single else action
