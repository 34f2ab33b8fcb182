"""DDPG (Lillicrap et al. 2016; the paper's Algorithm 1), stable-baselines style,
as an ``OffPolicyAlgorithm`` (``off_policy``); its hyper-parameters are the
config's ``ddpg`` section (``DDPGConfig``).

- The actor and critic are ``ballbot_drake.networks``' ``Actor`` and
  ``Critic``; the actor maps an observation to a normalised action in
  [-1, 1], which the algorithm maps affinely to the environment's Box
  [low, high].  The replay buffer and the critic see normalised actions.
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
  updates the actor is not trained.  With ``explicit_backward`` the same
  update runs with its gradients written out (``explicit_backward``).
- It acts, and learns, through ``policy``: the actor as the environment's
  controller applies it (``OffPolicyAlgorithm.applied``; with
  ``wedge_blend``, blended across the canonical wedge's edges).
"""

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F

from ballbot_drake.networks import Actor, Critic
from ballbot_drake.training.explicit_backward import ExplicitUpdate
from ballbot_drake.training.off_policy import OffPolicyAlgorithm, soft_update
from ballbot_drake.training.replay import Batch


class DDPG(OffPolicyAlgorithm):
    """Actor, critic, their targets and optimisers, and the exploration noise."""

    config_section = "ddpg"

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high,
                 config, noise_rng: np.random.Generator | None = None,
                 canonical_frame=None):
        """``config``: a ``DDPGConfig``; ``canonical_frame``: the env's, for
        ``wedge_blend`` (None: the robot's frame)."""
        super().__init__(obs_dim, act_dim, action_low, action_high, config, noise_rng,
                         canonical_frame)
        c = config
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
        self.noise = self.make_noise(noise_rng or np.random.default_rng())
        self.n_updates = 0
        self.actor_version = 0  # counts changes of the actor's weights
        # Parameter lists for the soft updates, built once.
        self._pairs = [
            (list(self.actor_target.parameters()), list(self.actor.parameters())),
            (list(self.critic_target.parameters()), list(self.critic.parameters())),
        ]
        self._explicit = ExplicitUpdate(self) if c.explicit_backward else None
        # The actor as the diagram applies it, and the same for the target;
        # self.actor stays the network that is saved.
        self.policy = self.applied(self.actor)
        self.policy_target = self.applied(self.actor_target)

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
