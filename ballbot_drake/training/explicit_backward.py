"""DDPG's update with the backward pass written out (``ddpg.explicit_backward``).

The same update as ``DDPG.update`` (critic step on the TD target, then the
actor step through the updated critic, then the soft updates), on the same
networks, with the same Adam optimisers and their state; only the way the
gradients are found differs.  Autograd records a graph at each forward pass
and walks it back, and ``nn.Module`` calls and ``Optimizer.step`` add their
own Python; for these small networks (64 x 64, batch 128) that costs more
than the arithmetic.  Here the forward pass keeps what the backward pass
needs, and the backward pass calls the kernels autograd calls
(``threshold_backward`` for ReLU, ``native_layer_norm_backward``,
``tanh_backward``, and a linear layer's products) in reverse order, without
a graph; Adam runs through torch's functional ``adam`` on the optimiser's
own state tensors.  The same kernels on the same numbers in the same order
(down to the L2 term's, ``(2 W) (0.5 critic_l2)``) give autograd's results
bit for bit: tests/test_ddpg.py compares every parameter and optimiser
state after several updates for four network layouts.

Why: with ``train.async_env`` the learner runs beside the simulation on a
two-CPU machine, where work on one CPU slows the other, and the updates
should leave the learner time to spare; here an update takes about half
autograd's time (docs/training.md, "Speed options"; benchmarks/train_speed.py
prints both).

For a hidden layer z = x W^T + b, y = LN(z) (or y = z), h = relu(y), from
dL/dh: dL/dy = dL/dh [h > 0]; dL/dz by the LayerNorm backward; dL/dW =
(dL/dz)^T x; dL/db = the batch sum of dL/dz; dL/dx = dL/dz W.
"""

import math

import torch
from torch import nn
from torch.optim.adam import adam

from ballbot_drake.training.replay import Batch

_aten = torch.ops.aten


def _weight_grad(x, dz):
    """dL/dW = (dL/dz)^T x, computed as autograd does, (x^T dL/dz)^T, so that
    the products round alike."""
    return x.t().mm(dz).t().contiguous()


class _Net:
    """A network's tensors, gathered once: per hidden layer (W, b, norm, n
    extra inputs joining there), norm = (shape, gain, offset, eps) or None;
    then the output layer's (W, b).  The tensors are the modules' own, which
    the optimisers, the soft updates and load_state_dict change in place."""

    def __init__(self, net: nn.Module, extra_dim: int = 0):
        """``net``: an Actor or a Critic (its body, output layer and obs_clip)."""
        body = net.body
        self.layers = []
        for k, (linear, norm) in enumerate(zip(body.linears, body.norms)):
            ln = None
            if isinstance(norm, nn.LayerNorm):
                ln = (norm.normalized_shape, norm.weight, norm.bias, norm.eps)
            self.layers.append((linear.weight, linear.bias, ln,
                                extra_dim if k == body.extra_layer else 0))
        self.out = (net.out.weight, net.out.bias)
        self.obs_clip = net.obs_clip

    def clip(self, obs):
        return obs if self.obs_clip is None else obs.clamp(-self.obs_clip, self.obs_clip)

    def forward(self, x, extra=None, keep: list | None = None):
        """The network's output before any tanh; ``keep`` collects, per hidden
        layer, what its backward pass needs: (x, z, mean, rstd, h)."""
        x = self.clip(x)
        for weight, bias, ln, n_extra in self.layers:
            if n_extra:
                x = torch.cat([x, extra], dim=-1)
            z = torch.addmm(bias, x, weight.t())
            y, mean, rstd = z, None, None
            if ln is not None:
                y, mean, rstd = torch.native_layer_norm(z, ln[0], ln[1], ln[2], ln[3])
            h = torch.relu(y)
            if keep is not None:
                keep.append((x, z, mean, rstd, h))
            x = h
        return torch.addmm(self.out[1], x, self.out[0].t())

    def backward(self, kept: list, d_out, grads: dict | None):
        """From dL/d(output): the gradients of the parameters into ``grads``
        (None: none wanted), and dL/d(extra input) returned (or None)."""
        w_out, b_out = self.out
        if grads is not None:
            grads[w_out], grads[b_out] = _weight_grad(kept[-1][4], d_out), d_out.sum(0)
        dh = d_out.mm(w_out)
        for k in range(len(self.layers) - 1, -1, -1):
            (weight, bias, ln, n_extra), (x, z, mean, rstd, h) = self.layers[k], kept[k]
            dz = _aten.threshold_backward(dh, h, 0)  # relu: where h > 0
            if ln is not None:
                want = grads is not None
                dz, d_gain, d_offset = _aten.native_layer_norm_backward(
                    dz, z, ln[0], mean, rstd, ln[1], ln[2], [True, want, want])
                if want:
                    grads[ln[1]], grads[ln[2]] = d_gain, d_offset
            if grads is not None:
                grads[weight], grads[bias] = _weight_grad(x, dz), dz.sum(0)
            if k == 0 and not n_extra:
                break  # the observations need no gradient
            dh = dz.mm(weight)
            if n_extra:
                d_extra = dh[:, -n_extra:]
                if grads is None or k == 0:
                    return d_extra  # nothing below needs a gradient
                dh = dh[:, :-n_extra]
        return None


class _Adam:
    """``optimizer.step()`` for gradients given as {parameter: gradient}: torch's
    functional ``adam`` on the optimiser's own state (so checkpoints are those
    of torch.optim.Adam), its lists rebuilt only when that state is replaced
    (load_state_dict) or still empty (the first step goes through torch)."""

    def __init__(self, optimizer: torch.optim.Adam):
        (group,) = optimizer.param_groups
        if group["amsgrad"]:
            raise ValueError("the explicit update's Adam does not do AMSGrad")
        self.optimizer = optimizer
        self.params = list(group["params"])
        self._state = None  # the optimizer.state the lists below come from
        self._lists = None

    def step(self, grads: dict) -> None:
        # The optimiser's current group and state: load_state_dict replaces both.
        group, params = self.optimizer.param_groups[0], self.params
        grad_list = [grads[p] for p in params]
        state = self.optimizer.state
        if state is not self._state:  # the first step, or after load_state_dict
            for p, g in zip(params, grad_list):
                p.grad = g
            self.optimizer.step()  # creates any missing state (every parameter has a grad)
            for p in params:
                p.grad = None
            self._state = state
            self._lists = [[state[p][name] for p in params]
                           for name in ("exp_avg", "exp_avg_sq", "step")]
            return
        exp_avgs, exp_avg_sqs, steps = self._lists
        beta1, beta2 = group["betas"]
        adam(params, grad_list, exp_avgs, exp_avg_sqs, [], steps,
             foreach=group["foreach"], capturable=group["capturable"],
             differentiable=group["differentiable"], fused=group["fused"],
             has_complex=False, decoupled_weight_decay=group["decoupled_weight_decay"],
             amsgrad=group["amsgrad"], beta1=beta1, beta2=beta2, lr=group["lr"],
             weight_decay=group["weight_decay"], eps=group["eps"],
             maximize=group["maximize"])


class ExplicitUpdate:
    """``DDPG.update`` with explicit gradients, for one agent."""

    def __init__(self, agent):
        self.agent = agent
        d = agent.act_dim
        self.actor, self.actor_target = _Net(agent.actor), _Net(agent.actor_target)
        self.critic, self.critic_target = _Net(agent.critic, d), _Net(agent.critic_target, d)
        self.critic_adam = _Adam(agent.critic_optimizer)
        self.actor_adam = _Adam(agent.actor_optimizer)
        self.l2_weights = agent.critic.l2_parameters()

    @torch.no_grad()
    def __call__(self, batch: Batch) -> dict:
        agent, c = self.agent, self.agent.config
        next_action = torch.tanh(self.actor_target.forward(batch.next_obs))
        next_q = self.critic_target.forward(batch.next_obs, next_action)
        target_q = batch.rewards + c.gamma * (1.0 - batch.terminated) * next_q

        # Critic: L = mean((Q - target)^2) + 0.5 critic_l2 sum(W^2), hidden W.
        kept = []
        q = self.critic.forward(batch.obs, batch.actions, kept)
        diff = q - target_q
        td_loss = diff.square().mean()
        grads = {}
        self.critic.backward(kept, diff * (2.0 / diff.numel()), grads)
        l2 = torch.zeros(())
        if c.critic_l2 > 0:
            l2 = 0.5 * c.critic_l2 * sum(w.square().sum() for w in self.l2_weights)
            for w in self.l2_weights:  # d/dW, in autograd's order of rounding
                grads[w] = grads[w] + (w * 2.0) * (0.5 * c.critic_l2)
        self.critic_adam.step(grads)

        actor_loss = math.nan
        if agent.n_updates >= c.critic_burn_in_steps:
            # Actor: L = -mean(Q(s, mu(s))) through the updated critic, whose
            # weights get no gradient.
            kept_actor, kept_critic = [], []
            action = torch.tanh(self.actor.forward(batch.obs, keep=kept_actor))
            q_pi = self.critic.forward(batch.obs, action, kept_critic)
            d_action = self.critic.backward(
                kept_critic, torch.full_like(q_pi, -1.0 / q_pi.numel()), None)
            grads = {}
            self.actor.backward(kept_actor, _aten.tanh_backward(d_action, action), grads)
            self.actor_adam.step(grads)
            agent.actor_version += 1
            actor_loss = -q_pi.mean().item()
        return agent.finish_update(td_loss, l2, actor_loss, q)
