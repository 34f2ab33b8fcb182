"""DDPG (Lillicrap et al. 2016; the paper's Algorithm 1), stable-baselines style.

Read top to bottom: the two networks, the soft update, then the agent.

- The actor maps an observation to a normalised action in [-1, 1] (tanh);
  the agent maps it affinely to the environment's Box [low, high].  The
  replay buffer and the critic see normalised actions.
- The critic Q(s, a) takes the action at the input of hidden layer
  ``critic_action_layer``: 1 (after the first hidden layer, as the DDPG paper
  and stable-baselines' LnMlpPolicy) or 0 (at the input, as SB3).
- Hidden layers: Linear -> LayerNorm (optional) -> ReLU, PyTorch's default
  init.  Output layers (weights and biases) start in U(-3e-3, 3e-3), so the
  actor's first actions are near 0 -- for a residual policy, "the controller
  alone".
- Observations are clipped to [-obs_clip, obs_clip] inside both networks.
- Critic L2 regularisation, as stable-baselines: the critic loss gets an
  explicit term 0.5 * critic_l2 * sum(W^2) over the hidden Linear layers'
  weight matrices only (no biases, no LayerNorm gains/offsets, no output
  layer).  Its gradient is critic_l2 * W: the same as Adam's coupled
  weight_decay on those tensors.  (Stable-baselines' name filter also caught
  the LayerNorm gains; an L2 pull of a gain toward 0 is not meant, so we
  leave them out.)
- One update: critic step on the TD target from the target networks, then
  the actor step through the *updated* critic (as SB3 and CleanRL), then soft
  updates of both targets.  During the first ``critic_burn_in_steps``
  updates the actor is not trained.
"""

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ballbot_drake.training.config import DDPGConfig
from ballbot_drake.training.explicit_backward import ExplicitUpdate
from ballbot_drake.training.noise import make_noise
from ballbot_drake.training.numpy_actor import NumpyActor, scale_action
from ballbot_drake.training.replay import Batch


class _MLP(nn.Module):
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


def _init_output(layer: nn.Linear, bound) -> None:
    if bound is not None:
        nn.init.uniform_(layer.weight, -bound, bound)
        nn.init.uniform_(layer.bias, -bound, bound)


def _clip(obs: torch.Tensor, obs_clip) -> torch.Tensor:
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
        self.body = _MLP(obs_dim, self.hidden_sizes, layer_norm)
        self.out = nn.Linear(self.body.out_dim, act_dim)
        _init_output(self.out, final_layer_init)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.out(self.body(_clip(obs, self.obs_clip))))


class Critic(nn.Module):
    """Q(s, a), the action joining at hidden layer ``action_layer``."""

    def __init__(self, obs_dim, act_dim, hidden_sizes=(64, 64), layer_norm=True,
                 obs_clip=5.0, final_layer_init=3e-3, action_layer=1):
        super().__init__()
        self.obs_clip = None if obs_clip is None else float(obs_clip)
        self.body = _MLP(obs_dim, hidden_sizes, layer_norm, act_dim, action_layer)
        self.out = nn.Linear(self.body.out_dim, 1)
        _init_output(self.out, final_layer_init)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.out(self.body(_clip(obs, self.obs_clip), action))

    def l2_parameters(self) -> list[torch.Tensor]:
        """The tensors under the L2 penalty: hidden-layer weight matrices."""
        return [linear.weight for linear in self.body.linears]


class WedgeBlendedActor(nn.Module):
    """The actor as the compound controller applies it in a canonical wedge
    (``control.symmetry.CanonicalFrame.act``), for ``ddpg.wedge_blend``:
    within the frame's ``blend_deg`` of the wedge's edge the action is
    blended with the mirror image of the action at the mirrored observation,
    by the frame's own weights (``CanonicalFrame.edge_weights``; they depend
    on the observation only).  Observations are the env's normalised ones;
    the tilt, tilt-rate and ball-velocity pairs share a scale each, so the
    mirrors act on them as on physical vectors.  Gradients flow through both
    evaluations of the actor."""

    PAIRS = (slice(0, 2), slice(2, 4), slice(5, 7))  # horizontal vectors

    def __init__(self, actor: Actor, frame):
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


def numpy_actor(actor: Actor) -> NumpyActor:
    """A NumPy copy of the actor (to act in another process, see remote_env)."""
    def array(tensor):
        return tensor.detach().numpy().copy()

    hidden = []
    for linear, norm in zip(actor.body.linears, actor.body.norms):
        if isinstance(norm, nn.LayerNorm):
            hidden.append((array(linear.weight), array(linear.bias), array(norm.weight),
                           array(norm.bias), norm.eps))
        else:
            hidden.append((array(linear.weight), array(linear.bias), None, None, 0.0))
    return NumpyActor(hidden, (array(actor.out.weight), array(actor.out.bias)), actor.obs_clip)


@torch.no_grad()
def soft_update(target: list[torch.Tensor], source: list[torch.Tensor], tau: float) -> None:
    """target <- tau * source + (1 - tau) * target, in place."""
    torch._foreach_mul_(target, 1.0 - tau)
    torch._foreach_add_(target, source, alpha=tau)


class DDPG:
    """Actor, critic, their targets and optimisers, and the exploration noise."""

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high,
                 config: DDPGConfig, noise_rng: np.random.Generator | None = None,
                 canonical_frame=None):
        self.config = c = config
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        self.action_low = np.asarray(action_low, dtype=np.float64).reshape(act_dim)
        self.action_high = np.asarray(action_high, dtype=np.float64).reshape(act_dim)
        if not (np.all(np.isfinite(self.action_low)) and np.all(np.isfinite(self.action_high))
                and np.all(self.action_high > self.action_low)):
            raise ValueError("DDPG needs a Box action space with finite bounds, low < high")

        self.actor = Actor(obs_dim, act_dim, c.hidden_sizes, c.layer_norm, c.obs_clip,
                           c.final_layer_init)
        self.critic = Critic(obs_dim, act_dim, c.hidden_sizes, c.layer_norm, c.obs_clip,
                             c.final_layer_init, c.critic_action_layer)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        fused = {"fused": True} if c.fused_adam else {}
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=c.actor_lr, **fused)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=c.critic_lr,
                                                 **fused)
        self.noise = make_noise(c.noise_type, act_dim, c.noise_sigma, c.noise_theta,
                                c.noise_dt, noise_rng or np.random.default_rng())
        self.n_updates = 0
        self.actor_version = 0  # counts changes of the actor's weights
        # Parameter lists for the soft updates, built once.
        self._pairs = [
            (list(self.actor_target.parameters()), list(self.actor.parameters())),
            (list(self.critic_target.parameters()), list(self.critic.parameters())),
        ]
        self._explicit = ExplicitUpdate(self) if c.explicit_backward else None
        # The actor as the diagram applies it: blended across the wedge's
        # edges (ddpg.wedge_blend, with the env's canonical frame), or itself
        # (in the robot's frame, with the blend at 0, or the option off); the
        # same for the target.  self.actor stays the network that is saved.
        self.policy, self.policy_target = self.actor, self.actor_target
        f = canonical_frame
        if c.wedge_blend and f is not None and f.blend_deg > 0.0:
            self.policy = WedgeBlendedActor(self.actor, f)
            self.policy_target = WedgeBlendedActor(self.actor_target, f)

    # ---- actions ---------------------------------------------------------

    def scale_action(self, unit_action: np.ndarray) -> np.ndarray:
        """[-1, 1] -> [low, high]."""
        return scale_action(unit_action, self.action_low, self.action_high)

    def unscale_action(self, action: np.ndarray) -> np.ndarray:
        """[low, high] -> [-1, 1]."""
        return 2.0 * (np.asarray(action) - self.action_low) / (
            self.action_high - self.action_low) - 1.0

    @torch.no_grad()
    def act_unit(self, obs: np.ndarray, noise: bool | np.ndarray = False) -> np.ndarray:
        """The actor's normalised action (float64), plus noise, clipped: a draw
        of the agent's noise process if ``noise`` is True, or the sample given."""
        obs_t = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        action = self.policy(obs_t).numpy().astype(np.float64)
        if isinstance(noise, (bool, np.bool_)):
            noise = self.noise() if noise else None
        if noise is not None:
            action = np.clip(action + noise, -1.0, 1.0)
        return action

    def act(self, obs: np.ndarray, noise: bool = False) -> np.ndarray:
        """The action in the environment's units."""
        return self.scale_action(self.act_unit(obs, noise))

    # ---- learning --------------------------------------------------------

    def update(self, batch: Batch) -> dict:
        """One gradient step of the critic, then (after burn-in) of the actor."""
        c = self.config
        if self._explicit is not None:  # the same update, gradients without autograd
            return self._explicit(batch)
        with torch.no_grad():
            next_q = self.critic_target(batch.next_obs, self.policy_target(batch.next_obs))
            target_q = batch.rewards + c.gamma * (1.0 - batch.terminated) * next_q
        q = self.critic(batch.obs, batch.actions)
        td_loss = F.mse_loss(q, target_q)
        critic_loss = td_loss
        l2 = torch.zeros(())
        if c.critic_l2 > 0:
            l2 = 0.5 * c.critic_l2 * sum(w.square().sum() for w in self.critic.l2_parameters())
            critic_loss = td_loss + l2
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        actor_loss = math.nan
        if self.n_updates >= c.critic_burn_in_steps:
            # The critic's weights need no gradient here: freeze them.
            self.critic.requires_grad_(False)
            loss = -self.critic(batch.obs, self.policy(batch.obs)).mean()
            self.critic.requires_grad_(True)
            self.actor_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.actor_optimizer.step()
            self.actor_version += 1
            actor_loss = loss.item()
        return self.finish_update(td_loss, l2, actor_loss, q)

    def finish_update(self, td_loss, l2, actor_loss: float, q) -> dict:
        """After the gradient steps: the soft updates, and the losses."""
        for target, source in self._pairs:
            soft_update(target, source, self.config.tau)
        self.n_updates += 1
        return {"critic_loss": td_loss.item(), "critic_l2": l2.item(),
                "actor_loss": actor_loss, "q_mean": q.mean().item()}

    # ---- saving ----------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "noise": self.noise.state_dict(),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_target.load_state_dict(state["critic_target"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.noise.load_state_dict(state["noise"])
        self.n_updates = int(state["n_updates"])
        self.actor_version += 1
