"""TD3 (Fujimoto et al. 2018, "Addressing Function Approximation Error in
Actor-Critic Methods"; Stable-Baselines3's TD3) as an ``OffPolicyAlgorithm``
(``off_policy``); its hyper-parameters are the config's ``td3`` section
(``TD3Config``).

What differs from DDPG (``ddpg.py``), TD3's three changes:

- twin critics: two ``Critic`` networks (one optimiser over both), each
  regressed on the same TD target, built from the *smaller* of the two
  target critics' values (clipped double Q-learning);
- target policy smoothing: the target action is the target actor's plus
  Gaussian noise N(0, target_policy_noise^2) clipped to
  [-target_noise_clip, target_noise_clip], the sum clipped to [-1, 1]
  (normalised units; drawn from torch's generator, which checkpoint.pt keeps);
- delayed updates: the actor, and all the target networks, are updated every
  ``policy_delay``-th update only (after the update counter is incremented,
  as SB3: with delay 2 the 2nd, 4th, ... updates), through the first critic.

Exploration (Gaussian noise on the normalised action), the replay buffer,
the loops and the policy file are DDPG's.  With one critic, no smoothing
and delay 1 it would be DDPG (as SB3 writes DDPG); ``ddpg.py`` stays its own.
It acts, and learns, through ``policy`` as DDPG does (``wedge_blend``).
"""

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ballbot_drake.networks import Actor, Critic
from ballbot_drake.training.off_policy import OffPolicyAlgorithm, soft_update
from ballbot_drake.training.replay import Batch


class TD3(OffPolicyAlgorithm):
    """Actor, twin critics, their targets and optimisers, and the exploration noise."""

    config_section = "td3"

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high,
                 config, noise_rng: np.random.Generator | None = None,
                 canonical_frame=None):
        """``config``: a ``TD3Config``."""
        super().__init__(obs_dim, act_dim, action_low, action_high, config, noise_rng,
                         canonical_frame)
        c = config
        self.actor = Actor(obs_dim, act_dim, c.hidden_sizes, c.layer_norm, c.obs_clip,
                           c.final_layer_init)
        self.critics = nn.ModuleList(
            Critic(obs_dim, act_dim, c.hidden_sizes, c.layer_norm, c.obs_clip,
                   c.final_layer_init, c.critic_action_layer) for _ in range(2))
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critics_target = copy.deepcopy(self.critics).requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=c.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=c.critic_lr)
        self.noise = self.make_noise(noise_rng or np.random.default_rng())
        self.n_updates = 0
        self.actor_version = 0
        self._pairs = [
            (list(self.actor_target.parameters()), list(self.actor.parameters())),
            (list(self.critics_target.parameters()), list(self.critics.parameters())),
        ]
        self.policy = self.applied(self.actor)
        self.policy_target = self.applied(self.actor_target)

    # ---- learning --------------------------------------------------------

    def target_actions(self, next_obs: torch.Tensor) -> torch.Tensor:
        """The smoothed target action: target actor + clipped noise, in [-1, 1]."""
        c = self.config
        action = self.policy_target(next_obs)
        if c.target_policy_noise > 0:
            noise = (torch.randn_like(action) * c.target_policy_noise).clamp(
                -c.target_noise_clip, c.target_noise_clip)
            action = (action + noise).clamp(-1.0, 1.0)
        return action

    def update(self, batch: Batch) -> dict:
        """One critic step on the clipped double-Q target; every ``policy_delay``-th
        update also an actor step and the soft updates of every target."""
        c = self.config
        with torch.no_grad():
            next_actions = self.target_actions(batch.next_obs)
            next_q = torch.minimum(*(q(batch.next_obs, next_actions)
                                     for q in self.critics_target))
            target_q = batch.rewards + c.gamma * (1.0 - batch.terminated) * next_q
        qs = [q(batch.obs, batch.actions) for q in self.critics]
        critic_loss = sum(F.mse_loss(q, target_q) for q in qs)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        self.n_updates += 1
        actor_loss = math.nan
        if self.n_updates % c.policy_delay == 0:
            critic = self.critics[0]
            critic.requires_grad_(False)
            loss = -critic(batch.obs, self.policy(batch.obs)).mean()
            critic.requires_grad_(True)
            self.actor_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.actor_optimizer.step()
            self.actor_version += 1
            actor_loss = loss.item()
            for target, source in self._pairs:
                soft_update(target, source, c.tau)
        return {"critic_loss": critic_loss.item(), "actor_loss": actor_loss,
                "q_mean": qs[0].mean().item()}

    # ---- saving ----------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critics": self.critics.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critics_target": self.critics_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "noise": self.noise.state_dict(),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critics.load_state_dict(state["critics"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critics_target.load_state_dict(state["critics_target"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.noise.load_state_dict(state["noise"])
        self.n_updates = int(state["n_updates"])
        self.actor_version += 1
