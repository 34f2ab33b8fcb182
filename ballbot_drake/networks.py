"""The actor and critic networks of the actor-critic algorithms.

- ``Actor``: observation -> normalised action in [-1, 1] (tanh); what a
  policy file holds (``policy_file``) and what ``PolicySystem`` runs.
- ``Critic``: Q(s, a), the action joining at the input of hidden layer
  ``action_layer``: 1 (after the first hidden layer, as the DDPG paper and
  stable-baselines' LnMlpPolicy) or 0 (at the input, as SB3).
- Hidden layers (``MLP``): Linear -> LayerNorm (optional) -> ReLU, PyTorch's
  default init.  Output layers (weights and biases) start in U(-a, a) for
  ``final_layer_init`` a (None: PyTorch's default), so that with a = 3e-3 the
  actor's first actions are near 0 -- for a residual policy, "the
  controller alone".
- Observations are clipped to [-obs_clip, obs_clip] inside both networks.
"""

import torch
import torch.nn.functional as F
from torch import nn


class MLP(nn.Module):
    """Hidden layers Linear -> [LayerNorm] -> ReLU, an extra input at one layer."""

    def __init__(self, in_dim, hidden_sizes, layer_norm, extra_dim=0, extra_layer=0):
        super().__init__()
        self.extra_layer = extra_layer if extra_dim else -1
        self.linears = nn.ModuleList()
        self.norms = nn.ModuleList()
        width_in = in_dim
        for k, width in enumerate(hidden_sizes):
            if k == self.extra_layer:
                width_in += extra_dim
            self.linears.append(nn.Linear(width_in, width))
            self.norms.append(nn.LayerNorm(width) if layer_norm else nn.Identity())
            width_in = width
        self.out_dim = width_in

    def forward(self, x, extra=None):
        for k, (linear, norm) in enumerate(zip(self.linears, self.norms)):
            if k == self.extra_layer:
                x = torch.cat([x, extra], dim=-1)
            x = F.relu(norm(linear(x)))
        return x


def init_output(layer: nn.Linear, bound) -> None:
    """The output layer's weights and biases in U(-bound, bound) (None: as they are)."""
    if bound is not None:
        nn.init.uniform_(layer.weight, -bound, bound)
        nn.init.uniform_(layer.bias, -bound, bound)


def clip_observation(obs: torch.Tensor, obs_clip) -> torch.Tensor:
    return obs if obs_clip is None else obs.clamp(-obs_clip, obs_clip)


class Actor(nn.Module):
    """mu(s): observation -> normalised action in [-1, 1]."""

    def __init__(self, obs_dim, act_dim, hidden_sizes=(64, 64), layer_norm=True,
                 obs_clip=5.0, final_layer_init=3e-3):
        super().__init__()
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        self.hidden_sizes = [int(n) for n in hidden_sizes]
        self.layer_norm = bool(layer_norm)
        self.obs_clip = None if obs_clip is None else float(obs_clip)
        self.body = MLP(obs_dim, self.hidden_sizes, layer_norm)
        self.out = nn.Linear(self.body.out_dim, act_dim)
        init_output(self.out, final_layer_init)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.out(self.body(clip_observation(obs, self.obs_clip))))


class Critic(nn.Module):
    """Q(s, a), the action joining at hidden layer ``action_layer``."""

    def __init__(self, obs_dim, act_dim, hidden_sizes=(64, 64), layer_norm=True,
                 obs_clip=5.0, final_layer_init=3e-3, action_layer=1):
        super().__init__()
        self.obs_clip = None if obs_clip is None else float(obs_clip)
        self.body = MLP(obs_dim, hidden_sizes, layer_norm, act_dim, action_layer)
        self.out = nn.Linear(self.body.out_dim, 1)
        init_output(self.out, final_layer_init)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.out(self.body(clip_observation(obs, self.obs_clip), action))

    def l2_parameters(self) -> list[torch.Tensor]:
        """The tensors under the L2 penalty: hidden-layer weight matrices."""
        return [linear.weight for linear in self.body.linears]
