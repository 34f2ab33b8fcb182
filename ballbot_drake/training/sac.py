"""SAC (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and
Applications": twin critics, a learned temperature; Stable-Baselines3's SAC)
as an ``OffPolicyAlgorithm`` (``off_policy``); its hyper-parameters are the
config's ``sac`` section (``SACConfig``).

What differs from DDPG (``ddpg.py``):

- The policy is a squashed Gaussian: a = tanh(u), u ~ N(mean(s), std(s)^2),
  with log-prob log N(u) - sum log(1 - tanh(u)^2 + 1e-6) (SB3's).  Its
  networks: ``self.actor`` is a plain ``Actor`` (``ballbot_drake.networks``)
  whose body and output layer are the Gaussian's trunk and mean head, so
  that ``self.actor(s)`` is tanh(mean(s)), SAC's deterministic action, and
  the policy file saves it unchanged (``PolicySystem`` loads it as any
  other); ``log_std_head`` is one more Linear on the trunk's output
  (log std clamped to [-20, 2], as SB3).
- Twin critics, no actor target; the TD target is
  r + gamma (1 - terminal) (min_i Q'_i(s', a') - alpha log pi(a'|s')), a'
  drawn from the current policy.  Critic loss 0.5 sum_i MSE, actor loss
  mean(alpha log pi(a|s) - min_i Q_i(s, a)) through the updated critics;
  the critics' targets soft-updated every ``target_update_interval`` updates.
- The temperature alpha: learned (``learn_ent_coef``, from ``ent_coef``,
  as log alpha with loss -log alpha (log pi + target_entropy), target
  entropy -act_dim unless ``target_entropy`` says) or fixed at ``ent_coef``;
  its rate is ``actor_lr`` (SB3: one rate for all).  The update's draws come
  from torch's generator, which checkpoint.pt keeps.
- Exploration is the policy's own: the algorithm's ``noise`` is a standard
  normal draw eps (``make_noise``: the loops draw it per step, from the
  run's or the env worker's stream, as DDPG's noise), and
  ``act_unit(obs, eps)`` is tanh(mean + std eps), not mean + noise; in an
  env's process (``train.async_env``, env workers) ``NumpySquashedGaussian``
  does the same.  No warm-up of uniform actions (SB3's first
  ``learning_starts`` steps): its warm-up is its own policy (the untrained
  one draws about tanh(N(0, 1))).
"""

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ballbot_drake.networks import Actor, Critic, clip_observation
from ballbot_drake.training.noise import ActionNoise, GaussianNoise
from ballbot_drake.training.numpy_actor import NumpyActor, numpy_actor
from ballbot_drake.training.off_policy import OffPolicyAlgorithm, soft_update
from ballbot_drake.training.replay import Batch

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SB3's clamp
TANH_EPS = 1e-6  # SB3's: log(1 - tanh(u)^2 + eps)


def squashed_log_prob(u: torch.Tensor, eps: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(tanh(u)) for u = mean + exp(log_std) eps, summed over the action."""
    gaussian = (-0.5 * eps.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    return gaussian - torch.log(1.0 - torch.tanh(u).square() + TANH_EPS).sum(-1)


class SAC(OffPolicyAlgorithm):
    """The squashed-Gaussian policy, twin critics and their targets, the
    temperature, their optimisers, and the standard normal draws it explores by."""

    config_section = "sac"

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high,
                 config, noise_rng: np.random.Generator | None = None,
                 canonical_frame=None):
        """``config``: a ``SACConfig``."""
        super().__init__(obs_dim, act_dim, action_low, action_high, config, noise_rng,
                         canonical_frame)
        c = config
        self.actor = Actor(obs_dim, act_dim, c.hidden_sizes, c.layer_norm, c.obs_clip,
                           c.final_layer_init)
        self.log_std_head = nn.Linear(self.actor.body.out_dim, act_dim)
        self.critics = nn.ModuleList(
            Critic(obs_dim, act_dim, c.hidden_sizes, c.layer_norm, c.obs_clip,
                   c.final_layer_init, c.critic_action_layer) for _ in range(2))
        self.critics_target = copy.deepcopy(self.critics).requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(
            [*self.actor.parameters(), *self.log_std_head.parameters()], lr=c.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=c.critic_lr)
        self.log_ent_coef = torch.tensor(math.log(c.ent_coef), requires_grad=c.learn_ent_coef)
        self.ent_coef_optimizer = (torch.optim.Adam([self.log_ent_coef], lr=c.actor_lr)
                                   if c.learn_ent_coef else None)
        self.target_entropy = float(-act_dim if c.target_entropy is None else c.target_entropy)
        self.noise = self.make_noise(noise_rng or np.random.default_rng())
        self.n_updates = 0
        self.actor_version = 0
        self._critic_pairs = (list(self.critics_target.parameters()),
                              list(self.critics.parameters()))
        self.policy = self.actor  # deterministic: tanh(mean) (validation: no wedge_blend)

    # ---- acting ----------------------------------------------------------

    def make_noise(self, rng: np.random.Generator) -> ActionNoise:
        """Standard normal draws (the Gaussian policy's eps), whatever noise fields say."""
        return GaussianNoise(self.act_dim, 1.0, rng)

    def gaussian(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, log std) of u, the pre-tanh action."""
        h = self.actor.body(clip_observation(obs, self.actor.obs_clip))
        log_std = self.log_std_head(h).clamp(LOG_STD_MIN, LOG_STD_MAX)
        return self.actor.out(h), log_std

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(tanh(u), log pi) for u drawn (reparameterised) from torch's generator."""
        mean, log_std = self.gaussian(obs)
        eps = torch.randn_like(mean)
        u = mean + log_std.exp() * eps
        return torch.tanh(u), squashed_log_prob(u, eps, log_std)

    @torch.no_grad()
    def act_unit(self, obs: np.ndarray, noise: bool | np.ndarray = False) -> np.ndarray:
        """tanh(mean) without noise; with it, tanh(mean + std eps) for eps the
        standard normal draw given (or drawn from ``noise`` if True)."""
        if isinstance(noise, (bool, np.bool_)):
            noise = self.noise() if noise else None
        obs_t = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        if noise is None:
            return self.actor(obs_t).numpy().astype(np.float64)
        mean, log_std = self.gaussian(obs_t)
        eps = torch.as_tensor(np.asarray(noise, dtype=np.float32))
        return torch.tanh(mean + log_std.exp() * eps).numpy().astype(np.float64)

    def remote_actor(self) -> "NumpySquashedGaussian":
        w, b = (t.detach().numpy().copy() for t in (self.log_std_head.weight,
                                                    self.log_std_head.bias))
        return NumpySquashedGaussian(numpy_actor(self.actor), w, b)

    # ---- learning --------------------------------------------------------

    def update(self, batch: Batch) -> dict:
        """Temperature, critics, actor; then (every ``target_update_interval``) the targets."""
        c = self.config
        actions_pi, log_prob = self.sample(batch.obs)
        ent_coef = self.log_ent_coef.detach().exp()
        ent_coef_loss = math.nan
        if self.ent_coef_optimizer is not None:
            loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
            self.ent_coef_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.ent_coef_optimizer.step()
            ent_coef_loss = loss.item()

        with torch.no_grad():
            next_actions, next_log_prob = self.sample(batch.next_obs)
            next_q = torch.minimum(*(q(batch.next_obs, next_actions)
                                     for q in self.critics_target))
            next_q = next_q - ent_coef * next_log_prob.unsqueeze(-1)
            target_q = batch.rewards + c.gamma * (1.0 - batch.terminated) * next_q
        qs = [q(batch.obs, batch.actions) for q in self.critics]
        critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in qs)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        self.critics.requires_grad_(False)
        q_pi = torch.minimum(*(q(batch.obs, actions_pi) for q in self.critics))
        self.critics.requires_grad_(True)
        actor_loss = (ent_coef * log_prob - q_pi.squeeze(-1)).mean()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optimizer.step()
        self.actor_version += 1

        self.n_updates += 1
        if self.n_updates % c.target_update_interval == 0:
            soft_update(*self._critic_pairs, c.tau)
        return {"critic_loss": critic_loss.item(), "actor_loss": actor_loss.item(),
                "ent_coef": ent_coef.item(), "ent_coef_loss": ent_coef_loss,
                "entropy": -log_prob.mean().item(), "q_mean": qs[0].mean().item()}

    # ---- saving ----------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "log_std_head": self.log_std_head.state_dict(),
            "critics": self.critics.state_dict(),
            "critics_target": self.critics_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "log_ent_coef": self.log_ent_coef.detach().clone(),
            "ent_coef_optimizer": (None if self.ent_coef_optimizer is None
                                   else self.ent_coef_optimizer.state_dict()),
            "noise": self.noise.state_dict(),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.log_std_head.load_state_dict(state["log_std_head"])
        self.critics.load_state_dict(state["critics"])
        self.critics_target.load_state_dict(state["critics_target"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        with torch.no_grad():
            self.log_ent_coef.copy_(state["log_ent_coef"])
        if self.ent_coef_optimizer is not None:
            self.ent_coef_optimizer.load_state_dict(state["ent_coef_optimizer"])
        self.noise.load_state_dict(state["noise"])
        self.n_updates = int(state["n_updates"])
        self.actor_version += 1


class NumpySquashedGaussian:
    """SAC's policy in NumPy for an env's process: ``act_unit(obs, eps)`` is
    tanh(mean + std eps), ``act_unit(obs)`` tanh(mean) (float32 like torch).
    (Unpickling it imports this module, and with it torch, in that process.)"""

    def __init__(self, mean: NumpyActor, log_std_w: np.ndarray, log_std_b: np.ndarray):
        self.mean_actor = mean
        self.log_std = (np.asarray(log_std_w, np.float32), np.asarray(log_std_b, np.float32))

    def _trunk(self, obs: np.ndarray) -> np.ndarray:
        a = self.mean_actor
        x = np.asarray(obs, dtype=np.float32)
        if a.obs_clip is not None:
            x = np.clip(x, np.float32(-a.obs_clip), np.float32(a.obs_clip))
        for w, b, gain, offset, eps in a.hidden:
            x = w @ x + b
            if gain is not None:
                centred = x - x.mean()
                x = centred / np.sqrt((centred * centred).mean() + np.float32(eps)) * gain + offset
            x = np.maximum(x, np.float32(0.0))
        return x

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act_unit(obs)

    def act_unit(self, obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        h = self._trunk(obs)
        w, b = self.mean_actor.out
        u = w @ h + b
        if noise is not None:
            lw, lb = self.log_std
            log_std = np.clip(lw @ h + lb, np.float32(LOG_STD_MIN), np.float32(LOG_STD_MAX))
            u = u + np.exp(log_std) * np.asarray(noise, np.float32)
        return np.tanh(u).astype(np.float64)
