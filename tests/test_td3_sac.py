"""TD3 and SAC beside DDPG: each trains through the loop, resumes bit for bit,
ships a deterministic policy that names its algorithm; TD3's smoothing and
delay, SAC's log-prob and temperature do what they say."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from ballbot_drake.params import ConfigError
from ballbot_drake.policy import load_policy
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.config import SACConfig, TD3Config, load_training_config
from ballbot_drake.training.loop import train
from ballbot_drake.training.replay import Batch
from ballbot_drake.training.sac import SAC, squashed_log_prob
from ballbot_drake.training.td3 import TD3

CONFIGS = Path(__file__).resolve().parents[1] / "training" / "configs"


def small(alg: str, steps: int, **changes) -> dict:
    """Pendulum (200-step episodes), small networks, a checkpoint at step 200."""
    out = {f"{alg}.hidden_sizes": [16, 16], f"{alg}.batch_size": 16,
           f"{alg}.buffer_size": 1000, f"{alg}.learning_starts": 50,
           "train.eval_every": 200, "train.eval_episodes": 1, "train.checkpoint_every": 200,
           "train.seed": 5, "train.total_steps": steps}
    if alg == "td3":
        out["td3.warmup_steps"] = 50
    return {**out, **changes}


def config(alg: str, steps: int, **changes):
    return load_training_config(CONFIGS / f"pendulum_{alg}.yaml", small(alg, steps, **changes))


def flat(value, prefix=""):
    """Every tensor and number of a checkpoint (its logs and wall time left out)."""
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if k not in ("logs", "wall_time"):
                out.update(flat(v, f"{prefix}/{k}"))
        return out
    if isinstance(value, (list, tuple)):
        out = {}
        for i, v in enumerate(value):
            out.update(flat(v, f"{prefix}/{i}"))
        return out
    return {prefix: value}


def assert_same_checkpoint(a: Path, b: Path) -> None:
    ta, tb = flat(read_checkpoint(a)), flat(read_checkpoint(b))
    assert ta.keys() == tb.keys()
    for key, value in ta.items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value, tb[key]), key
        elif isinstance(value, float) and math.isnan(value):
            assert math.isnan(tb[key]), key
        else:
            assert value == tb[key], key


@pytest.mark.parametrize("alg", ["td3", "sac"])
def test_trains_resumes_exactly_and_ships_a_deterministic_policy(tmp_path, alg):
    train(config(alg, 200), tmp_path / "a", progress=False)
    saved = read_checkpoint(tmp_path / "a" / CHECKPOINT)
    assert saved["counters"]["step"] == 200 and saved["config"]["algorithm"] == alg
    assert saved["agent"]["n_updates"] == 150  # one an env step from step 51
    # Resumed to 204 (four more updates: TD3's delayed actor step among them)
    # against straight to 204: the same bit for bit.
    shutil.copytree(tmp_path / "a", tmp_path / "a2")
    train(config(alg, 204), tmp_path / "a2", resume=True, progress=False)
    result = train(config(alg, 204), tmp_path / "b", progress=False)
    assert_same_checkpoint(tmp_path / "a2" / CHECKPOINT, tmp_path / "b" / CHECKPOINT)
    assert np.isfinite(result.losses["actor_loss"]) and np.isfinite(result.losses["critic_loss"])

    # The policy file: the deterministic actor, loaded as any other, naming its algorithm.
    policy = load_policy(tmp_path / "b" / "policy.pt")
    assert policy.metadata["config"]["algorithm"] == alg
    assert json.loads((tmp_path / "b" / "policy.json").read_text())["config"]["algorithm"] == alg
    agent = read_checkpoint(tmp_path / "b" / CHECKPOINT)["agent"]
    for name, tensor in agent["actor"].items():
        assert torch.equal(policy.actor.state_dict()[name], tensor), name
    obs = np.array([0.3, -0.9, 1.5])
    assert np.array_equal(policy.act(obs), policy.act(obs))


def test_existing_yaml_files_load_unchanged_and_the_sections_are_checked():
    for name in ("pendulum", "paper", "paper_fast", "paper_dr", "paper_symmetric"):
        assert load_training_config(CONFIGS / f"{name}.yaml").algorithm == "ddpg"
    assert load_training_config(CONFIGS / "pendulum_td3.yaml").td3.learning_starts == 10000
    assert load_training_config(CONFIGS / "pendulum_sac.yaml").sac.actor_lr == 1e-3
    assert load_training_config(CONFIGS / "pendulum.yaml", {"algorithm": "td3"}).td3 == TD3Config()
    for changes, message in [
        ({"td3.policy_delay": 0}, "td3.policy_delay' must be at least 1"),
        ({"td3.target_noise_clip": -0.1}, "td3.target_noise_clip' must be a non-negative"),
        ({"td3.noise_type": "pink"}, "td3.noise_type' must be one of"),
        ({"sac.ent_coef": 0.0}, "sac.ent_coef' must be a positive"),
        ({"sac.warmup": "uniform", "sac.warmup_steps": 10}, "sac.warmup_steps' must be 0"),
        ({"sac.batch_size": 10**7}, "must not exceed sac.buffer_size"),
    ]:
        with pytest.raises(ConfigError, match=message):
            load_training_config(CONFIGS / "pendulum.yaml", changes)


def batch(obs_dim=3, act_dim=1, n=32, seed=0) -> Batch:
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(n, obs_dim, generator=g),
                 torch.rand(n, act_dim, generator=g) * 2 - 1,
                 torch.randn(n, 1, generator=g), torch.randn(n, obs_dim, generator=g),
                 (torch.rand(n, 1, generator=g) < 0.1).float())


def params(module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def same(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a, b))


def td3(**changes) -> TD3:
    c = TD3Config(hidden_sizes=[16, 16], **changes)
    return TD3(3, 1, [-2.0], [2.0], c, noise_rng=np.random.default_rng(0))


def test_td3_delays_the_actor_and_target_updates():
    torch.manual_seed(0)
    agent = td3(policy_delay=3)
    b = batch()
    for k in range(1, 7):
        actor, targets = params(agent.actor), params(agent.actor_target)
        critics_t, critics = params(agent.critics_target), params(agent.critics)
        losses = agent.update(b)
        assert not same(critics, params(agent.critics))  # the critics learn every update
        delayed = k % 3 == 0
        assert same(actor, params(agent.actor)) != delayed, k
        assert same(targets, params(agent.actor_target)) != delayed, k
        assert same(critics_t, params(agent.critics_target)) != delayed, k
        assert math.isnan(losses["actor_loss"]) != delayed
    assert agent.n_updates == 6 and agent.actor_version == 2


def test_td3_smooths_the_target_action_and_takes_the_smaller_target_q():
    torch.manual_seed(0)
    agent = td3(target_policy_noise=5.0, target_noise_clip=0.3)
    b = batch()
    plain = agent.actor_target(b.next_obs).detach()
    smoothed = agent.target_actions(b.next_obs)
    assert not torch.equal(smoothed, plain)
    assert ((smoothed - plain).abs() <= 0.3 + 1e-6).all()
    assert (smoothed.abs() <= 1).all()
    unsmoothed = td3(target_policy_noise=0.0)
    assert torch.equal(unsmoothed.target_actions(b.next_obs),
                       unsmoothed.actor_target(b.next_obs))
    # The critic loss is that of the clipped double-Q target on the smoothed action.
    with torch.no_grad():
        agent.critics_target[1].out.bias += 3.0  # the second target critic reads higher
    rng = torch.get_rng_state()
    with torch.no_grad():
        a = agent.target_actions(b.next_obs)
        q1, q2 = (q(b.next_obs, a) for q in agent.critics_target)
        assert (q2 > q1).all()
        target = b.rewards + agent.config.gamma * (1 - b.terminated) * q1
        expected = sum(torch.nn.functional.mse_loss(q(b.obs, b.actions), target)
                       for q in agent.critics)
    torch.set_rng_state(rng)
    assert agent.update(b)["critic_loss"] == pytest.approx(expected.item(), rel=1e-6)


def sac(**changes) -> SAC:
    c = SACConfig(hidden_sizes=[16, 16], **changes)
    return SAC(3, 2, [-2.0, -1.0], [2.0, 1.0], c, noise_rng=np.random.default_rng(0))


def test_sac_log_prob_matches_the_direct_computation():
    torch.manual_seed(1)
    # |u| <= 2, where SB3's 1e-6 in log(1 - tanh(u)^2 + 1e-6) shifts it by < 2e-5 a component
    mean, log_std = torch.randn(64, 2) * 0.5, torch.randn(64, 2) * 0.3 - 0.5
    u = torch.rand(64, 2) * 4 - 2
    eps = (u - mean) / log_std.exp()
    normal = torch.distributions.Normal(mean, log_std.exp())
    tanh = torch.distributions.transforms.TanhTransform()
    direct = (normal.log_prob(u) - tanh.log_abs_det_jacobian(u, torch.tanh(u))).sum(-1)
    torch.testing.assert_close(squashed_log_prob(u, eps, log_std), direct, rtol=0, atol=2e-4)
    # sample() draws a = tanh(u) with that log-prob, u from the agent's Gaussian.
    agent, obs = sac(), torch.randn(64, 3)
    state = torch.get_rng_state()
    action, log_prob = agent.sample(obs)
    torch.set_rng_state(state)
    m, s = agent.gaussian(obs)
    eps = torch.randn_like(m)
    u = m + s.exp() * eps
    torch.testing.assert_close(action, torch.tanh(u))
    torch.testing.assert_close(log_prob, (torch.distributions.Normal(m, s.exp()).log_prob(u)
                                          - tanh.log_abs_det_jacobian(u, torch.tanh(u))).sum(-1),
                               rtol=0, atol=2e-4)


def test_sac_acts_tanh_of_its_mean_and_samples_with_the_draw_given():
    agent = sac()
    obs = np.array([0.2, -0.4, 1.1])
    mean, log_std = agent.gaussian(torch.as_tensor(obs, dtype=torch.float32))
    assert np.array_equal(agent.act_unit(obs), torch.tanh(mean).detach().numpy())
    assert np.array_equal(agent.act_unit(obs), agent.actor(torch.tensor(obs).float())
                          .detach().numpy())
    eps = np.array([0.5, -1.5])
    sampled = np.tanh((mean + log_std.exp() * torch.tensor(eps).float()).detach().numpy())
    np.testing.assert_allclose(agent.act_unit(obs, eps), sampled, atol=1e-6)
    remote = agent.remote_actor()  # the env process's copy (NumPy)
    np.testing.assert_allclose(remote.act_unit(obs, eps), agent.act_unit(obs, eps), atol=1e-5)
    np.testing.assert_allclose(remote.act_unit(obs), agent.act_unit(obs), atol=1e-5)
    assert agent.noise().shape == (2,)  # its exploration: standard normal draws


@pytest.mark.parametrize("target", [-8.0, 3.0])
def test_sac_temperature_moves_toward_the_target_entropy(target):
    torch.manual_seed(0)
    agent, b = sac(target_entropy=target), batch(act_dim=2)
    losses = [agent.update(b) for _ in range(20)]
    alphas = [r["ent_coef"] for r in losses]
    # Entropy above the target: alpha falls; below it: alpha rises.
    assert all(r["entropy"] > target for r in losses) == (target < 0)
    assert (alphas[-1] < alphas[0]) == (target < 0) and alphas[0] == pytest.approx(1.0)
    fixed = sac(ent_coef=0.2, learn_ent_coef=False)
    assert all(fixed.update(b)["ent_coef"] == pytest.approx(0.2) for _ in range(3))
