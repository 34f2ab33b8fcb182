"""The DDPG agent's pieces: buffer, noise, networks, soft update, L2, config, policy file."""

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from ballbot_drake.networks import Actor, Critic
from ballbot_drake.params import ConfigError
from ballbot_drake.policy_file import PolicyFileError, load_policy, save_policy
from ballbot_drake.training.config import (
    DDPGConfig,
    config_from_dict,
    config_to_dict,
    load_training_config,
)
from ballbot_drake.training.ddpg import DDPG
from ballbot_drake.training.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from ballbot_drake.training.numpy_actor import numpy_actor
from ballbot_drake.training.off_policy import soft_update
from ballbot_drake.training.replay import ReplayBuffer

CONFIGS = Path(__file__).resolve().parents[1] / "training" / "configs"


def small_config(**changes) -> DDPGConfig:
    return DDPGConfig(**{"hidden_sizes": [16, 16], "batch_size": 8, "buffer_size": 64,
                         **changes})


def make_agent(seed=0, **changes) -> DDPG:
    torch.manual_seed(seed)
    return DDPG(3, 2, [-2.0, -1.0], [2.0, 3.0], small_config(**changes),
                noise_rng=np.random.default_rng(seed))


def fill(buffer: ReplayBuffer, n: int, obs_dim=3, act_dim=2, start=0) -> None:
    for i in range(start, start + n):
        buffer.add(np.full(obs_dim, i), np.full(act_dim, i / 100), float(i),
                   np.full(obs_dim, i + 0.5), i % 3 == 0)


# ---- replay buffer ---------------------------------------------------------


def test_buffer_wraps_around_overwriting_the_oldest():
    buffer = ReplayBuffer(5, 3, 2, np.random.default_rng(0))
    fill(buffer, 3)
    assert (len(buffer), buffer.pos) == (3, 3)
    fill(buffer, 4, start=3)  # transitions 0..6 into 5 slots
    assert (len(buffer), buffer.pos) == (5, 2)
    assert buffer.obs[:, 0].tolist() == [5, 6, 2, 3, 4]
    assert buffer.rewards[:, 0].tolist() == [5, 6, 2, 3, 4]
    assert buffer.next_obs[:, 0].tolist() == [5.5, 6.5, 2.5, 3.5, 4.5]
    assert buffer.terminated[:, 0].tolist() == [0, 1, 0, 1, 0]


def test_buffer_samples_uniformly_from_the_filled_part_only():
    buffer = ReplayBuffer(100, 3, 2, np.random.default_rng(1))
    fill(buffer, 10)
    batch = buffer.sample(5000)
    assert batch.obs.shape == (5000, 3) and batch.actions.shape == (5000, 2)
    assert batch.rewards.shape == (5000, 1) and batch.terminated.shape == (5000, 1)
    values = batch.obs[:, 0].numpy()
    counts = np.bincount(values.astype(int), minlength=10)
    assert len(counts) == 10 and counts.min() > 400  # ~500 each of 0..9, none beyond
    # Each sampled row is one whole transition.
    np.testing.assert_array_equal(batch.rewards[:, 0].numpy(), values)
    np.testing.assert_allclose(batch.next_obs[:, 0].numpy(), values + 0.5)


def test_buffer_state_round_trip_continues_the_same_samples():
    a = ReplayBuffer(8, 3, 2, np.random.default_rng(2))
    fill(a, 11)
    b = ReplayBuffer(8, 3, 2, np.random.default_rng(99))
    b.load_state_dict(copy.deepcopy(a.state_dict()))
    assert (b.pos, b.size) == (a.pos, a.size)
    for _ in range(3):
        torch.testing.assert_close(a.sample(4).obs, b.sample(4).obs, rtol=0, atol=0)


# ---- noise -----------------------------------------------------------------


def test_gaussian_noise_has_the_configured_sigma():
    noise = GaussianNoise(2, 0.3, np.random.default_rng(0))
    samples = np.array([noise() for _ in range(20000)])
    assert np.all(np.abs(samples.std(axis=0) - 0.3) < 0.01)
    assert np.all(np.abs(samples.mean(axis=0)) < 0.01)


def test_ou_noise_is_correlated_resets_to_zero_and_restores_its_state():
    noise = OrnsteinUhlenbeckNoise(1, 0.2, 0.15, 0.01, np.random.default_rng(0))
    xs = np.array([noise()[0] for _ in range(2000)])
    assert np.corrcoef(xs[:-1], xs[1:])[0, 1] > 0.95  # a slowly drifting process
    state = copy.deepcopy(noise.state_dict())
    expected = [noise()[0] for _ in range(5)]
    other = OrnsteinUhlenbeckNoise(1, 0.2, 0.15, 0.01, np.random.default_rng(7))
    other.load_state_dict(state)
    assert [other()[0] for _ in range(5)] == expected
    noise.reset()
    assert noise.x.tolist() == [0.0]


# ---- networks --------------------------------------------------------------


def test_actor_output_is_bounded_and_starts_near_zero():
    torch.manual_seed(0)
    actor = Actor(4, 3, [64, 64], layer_norm=True, obs_clip=5.0, final_layer_init=3e-3)
    obs = torch.randn(1000, 4) * 100
    out = actor(obs)
    assert out.shape == (1000, 3)
    assert out.abs().max() < 0.1  # U(-3e-3, 3e-3) output layer: the residual starts ~0
    with torch.no_grad():
        actor.out.weight.mul_(1e4)  # saturate: tanh keeps it in [-1, 1]
    assert actor(obs).abs().max() <= 1.0


def test_agent_maps_actions_affinely_to_the_box():
    agent = make_agent()
    np.testing.assert_allclose(agent.scale_action([-1, -1]), [-2, -1])
    np.testing.assert_allclose(agent.scale_action([1, 1]), [2, 3])
    np.testing.assert_allclose(agent.scale_action([0, 0]), [0, 1])
    np.testing.assert_allclose(agent.unscale_action(agent.scale_action([0.3, -0.7])),
                               [0.3, -0.7])
    actions = np.array([agent.act(np.random.randn(3) * 10, noise=True) for _ in range(200)])
    assert np.all(actions >= [-2, -1]) and np.all(actions <= [2, 3])


def test_observations_are_clipped_inside_the_networks():
    torch.manual_seed(0)
    actor = Actor(2, 1, [8], layer_norm=False, obs_clip=5.0)
    assert torch.equal(actor(torch.tensor([[7.0, -9.0]])), actor(torch.tensor([[5.0, -5.0]])))
    unclipped = Actor(2, 1, [8], layer_norm=False, obs_clip=None)
    unclipped.load_state_dict(actor.state_dict())
    assert not torch.equal(unclipped(torch.tensor([[70.0, -90.0]])),
                           unclipped(torch.tensor([[5.0, -5.0]])))


@pytest.mark.parametrize("layer_norm,obs_clip", [(True, 5.0), (False, 5.0), (True, None)])
def test_numpy_actor_matches_the_torch_actor(layer_norm, obs_clip):
    """The copy that acts in the env's process (train.async_env)."""
    torch.manual_seed(0)
    actor = Actor(7, 2, (64, 64), layer_norm, obs_clip, final_layer_init=None)
    with torch.no_grad():  # non-trivial gains and offsets, outputs away from 0
        for p in actor.parameters():
            p.add_(0.3 * torch.randn_like(p))
    copy_ = numpy_actor(actor)
    obs = np.random.default_rng(1).normal(0.0, 4.0, size=(200, 7))  # some beyond the clip
    want = actor(torch.as_tensor(obs, dtype=torch.float32)).detach().numpy()
    got = np.array([copy_(o) for o in obs])
    assert got.dtype == np.float64 and got.shape == (200, 2)
    assert np.abs(want).max() > 0.5  # a test of something
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)  # float32 rounding
    # Acting with a given noise sample, as DDPG.act_unit does (and clipped).
    agent = make_agent(layer_norm=layer_norm, obs_clip=obs_clip)
    agent_copy = numpy_actor(agent.actor)
    for o in np.random.default_rng(2).normal(0.0, 2.0, size=(20, 3)):
        noise = np.random.default_rng(3).normal(0.0, 2.0, size=2)
        np.testing.assert_allclose(agent_copy.act_unit(o, noise), agent.act_unit(o, noise),
                                   rtol=0, atol=1e-6)
    # A copy: training the actor afterwards leaves it alone.
    with torch.no_grad():
        actor.out.bias.add_(1.0)
    np.testing.assert_array_equal(copy_(obs[0]), got[0])


def test_critic_takes_the_action_after_its_first_layer_or_at_its_input():
    after = Critic(5, 2, [64, 64], layer_norm=True, action_layer=1)
    assert [lin.in_features for lin in after.body.linears] == [5, 66]
    at_input = Critic(5, 2, [64, 64], layer_norm=False, action_layer=0)
    assert [lin.in_features for lin in at_input.body.linears] == [7, 64]
    assert after(torch.zeros(3, 5), torch.zeros(3, 2)).shape == (3, 1)


def test_critic_l2_covers_hidden_weights_only():
    agent = make_agent(critic_l2=0.1, layer_norm=True)
    critic = agent.critic
    hidden_weights = [lin.weight for lin in critic.body.linears]
    assert [id(p) for p in critic.l2_parameters()] == [id(w) for w in hidden_weights]
    # The term's gradient: critic_l2 * W on hidden weights, zero elsewhere.
    l2 = 0.5 * 0.1 * sum(w.square().sum() for w in critic.l2_parameters())
    critic.zero_grad()
    l2.backward()
    for name, p in critic.named_parameters():
        if any(p is w for w in hidden_weights):
            torch.testing.assert_close(p.grad, 0.1 * p.detach())
        else:  # biases, LayerNorm gains and offsets, the output layer
            assert p.grad is None or torch.all(p.grad == 0), name
    # update() reports the same value.
    buffer = ReplayBuffer(64, 3, 2, np.random.default_rng(0))
    fill(buffer, 20)
    expected = l2.item()
    losses = agent.update(buffer.sample(8))
    assert losses["critic_l2"] == pytest.approx(expected, rel=1e-6)


def test_soft_update_math():
    target = [torch.tensor([1.0, 2.0]), torch.tensor([[3.0]])]
    source = [torch.tensor([5.0, -2.0]), torch.tensor([[0.0]])]
    soft_update(target, source, 0.25)
    torch.testing.assert_close(target[0], torch.tensor([2.0, 1.0]))
    torch.testing.assert_close(target[1], torch.tensor([[2.25]]))


def test_update_moves_targets_by_tau_toward_the_trained_networks():
    agent = make_agent(tau=0.1, learning_starts=0)
    buffer = ReplayBuffer(64, 3, 2, np.random.default_rng(0))
    fill(buffer, 30)
    before = copy.deepcopy(agent.critic_target.state_dict())
    actor_before = copy.deepcopy(agent.actor_target.state_dict())
    losses = agent.update(buffer.sample(8))
    assert set(losses) == {"critic_loss", "critic_l2", "actor_loss", "q_mean"}
    for net, target, old in ((agent.critic, agent.critic_target, before),
                             (agent.actor, agent.actor_target, actor_before)):
        for name, value in target.state_dict().items():
            expected = 0.1 * net.state_dict()[name] + 0.9 * old[name]
            torch.testing.assert_close(value, expected, rtol=1e-6, atol=1e-7)
        # Outside autograd: no graph that grows with every update.
        for p in target.parameters():
            assert not p.requires_grad and p.grad_fn is None


def test_critic_burn_in_leaves_the_actor_alone():
    agent = make_agent(critic_burn_in_steps=2)
    buffer = ReplayBuffer(64, 3, 2, np.random.default_rng(0))
    fill(buffer, 30)
    actor0 = copy.deepcopy(agent.actor.state_dict())
    critic0 = copy.deepcopy(agent.critic.state_dict())
    for _ in range(2):
        losses = agent.update(buffer.sample(8))
        assert np.isnan(losses["actor_loss"])
    assert all(torch.equal(v, actor0[k]) for k, v in agent.actor.state_dict().items())
    assert not all(torch.equal(v, critic0[k]) for k, v in agent.critic.state_dict().items())
    losses = agent.update(buffer.sample(8))
    assert np.isfinite(losses["actor_loss"])
    assert not all(torch.equal(v, actor0[k]) for k, v in agent.actor.state_dict().items())


def test_agent_state_dict_restores_everything():
    a, b = make_agent(seed=0, noise_type="ou"), make_agent(seed=1, noise_type="ou")
    buffer = ReplayBuffer(64, 3, 2, np.random.default_rng(0))
    fill(buffer, 30)
    for _ in range(3):
        a.update(buffer.sample(8))
        a.act(np.zeros(3), noise=True)
    b.load_state_dict(copy.deepcopy(a.state_dict()))
    batch = buffer.sample(8)
    assert a.update(batch) == b.update(batch)
    for net in ("actor", "critic", "actor_target", "critic_target"):
        sa, sb = getattr(a, net).state_dict(), getattr(b, net).state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa)
    np.testing.assert_array_equal(a.act(np.ones(3), noise=True), b.act(np.ones(3), noise=True))


@pytest.mark.parametrize("layer_norm,action_layer,critic_l2,obs_clip,fused,hidden", [
    (True, 1, 1e-5, 5.0, True, [16, 16]),  # paper.yaml's networks
    (False, 0, 1e-5, 5.0, True, [16, 16]),  # SB3's layout (benchmarks/train_speed.py)
    (True, 0, 0.0, None, False, [16, 16]),
    (False, 1, 1e-3, 0.5, False, [16, 16]),  # a tight clip: some observations clipped
    (True, 2, 1e-5, 5.0, True, [16, 12, 8]),  # the action joins the last of three
])
def test_explicit_backward_gives_autograds_updates(layer_norm, action_layer, critic_l2,
                                                   obs_clip, fused, hidden):
    """ddpg.explicit_backward: the same parameters, optimiser states and losses as
    autograd, through the critic burn-in and after a checkpoint round trip.  Both
    run the same kernels on the same numbers in the same order, which is bit for
    bit on the Intel machine it was written on; on an AMD EPYC the BLAS takes
    another path for one of the weight gradients (the first critic layer's),
    1 ulp apart (relative 1e-7).  So: equal to float32 rounding, 5e-7 of each
    tensor's own scale (4 ulps; leaving out the critic's L2 term, 1e-5, is 4.8e-5 off)."""
    options = dict(layer_norm=layer_norm, critic_action_layer=action_layer,
                   critic_l2=critic_l2, obs_clip=obs_clip, fused_adam=fused,
                   critic_burn_in_steps=2, hidden_sizes=hidden)
    auto = make_agent(**options)
    explicit = make_agent(**options, explicit_backward=True)
    buffer = ReplayBuffer(64, 3, 2, np.random.default_rng(0))
    fill(buffer, 40)

    def close(x, y, what):
        scale = float(y.abs().max()) if y.numel() else 0.0
        torch.testing.assert_close(x, y, rtol=0, atol=5e-7 * scale, msg=what)

    def same(a, b):
        for net in ("actor", "critic", "actor_target", "critic_target"):
            sa, sb = getattr(a, net).state_dict(), getattr(b, net).state_dict()
            for key in sa:
                close(sb[key], sa[key], f"{net}.{key}")
        for opt in ("actor_optimizer", "critic_optimizer"):
            sa, sb = getattr(a, opt).state_dict(), getattr(b, opt).state_dict()
            for i, state in sa["state"].items():
                for key, value in state.items():
                    close(sb["state"][i][key], value, f"{opt} {i} {key}")

    def update_both(a, b, n):
        for _ in range(n):
            batch = buffer.sample(8)
            la, lb = a.update(batch), b.update(batch)
            assert la.keys() == lb.keys()
            for key in la:
                assert la[key] == pytest.approx(lb[key], rel=1e-6, abs=1e-12) or (
                    math.isnan(la[key]) and math.isnan(lb[key]))

    update_both(auto, explicit, 6)
    assert explicit.actor_version == auto.actor_version == 4
    same(auto, explicit)
    # A checkpoint replaces the optimisers' state tensors: the explicit update
    # must use the new ones.
    resumed = make_agent(seed=5, **options, explicit_backward=True)
    for _ in range(3):  # its own optimiser state first
        resumed.update(buffer.sample(8))
    resumed.load_state_dict(copy.deepcopy(auto.state_dict()))
    update_both(auto, resumed, 3)
    same(auto, resumed)


# ---- configuration ---------------------------------------------------------


def test_shipped_configs_load():
    paper = load_training_config(CONFIGS / "paper.yaml")
    assert paper.env_id == "BallbotRecovery-v0"
    d = paper.ddpg
    assert (d.actor_lr, d.critic_lr, d.critic_l2, d.batch_size, d.buffer_size) == (
        1e-4, 1e-4, 1e-5, 128, 50_000)
    assert (d.gamma, d.tau, d.hidden_sizes, d.layer_norm, d.obs_clip) == (
        0.99, 0.001, [64, 64], True, 5.0)
    assert d.gradient_steps_per_env_step == 0.5 and d.warmup == "zero"
    pendulum = load_training_config(CONFIGS / "pendulum.yaml")
    assert pendulum.env_id == "Pendulum-v1" and pendulum.ddpg.obs_clip is None
    assert config_from_dict(config_to_dict(paper)) == paper


@pytest.mark.parametrize("text, field", [
    ("ddpg:\n  learning_rate: 0.1\n", "ddpg.learning_rate"),
    ("ddpg:\n  actor_lr: fast\n", "ddpg.actor_lr"),
    ("ddpg:\n  actor_lr: -0.001\n", "ddpg.actor_lr"),
    ("ddpg:\n  batch_size: 1000\n  buffer_size: 500\n", "ddpg.batch_size"),
    ("ddpg:\n  noise_type: pink\n", "ddpg.noise_type"),
    ("ddpg:\n  obs_clip: 0\n", "ddpg.obs_clip"),
    ("ddpg:\n  hidden_sizes: [64, 0.5]\n", "ddpg.hidden_sizes"),
    ("train:\n  eval_every: 0\n", "train.eval_every"),
    ("trian:\n  seed: 1\n", "trian"),
    ("ddpg:\n  wedge_blend: true\ntrain:\n  env_workers: 2\n", "ddpg.wedge_blend"),
    ("ddpg:\n  wedge_blend: true\n  explicit_backward: true\n", "ddpg.wedge_blend"),
])
def test_bad_config_values_name_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=f"'{field}'"):
        load_training_config(path)


def test_null_disables_obs_clip(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("ddpg:\n  obs_clip: null\n  final_layer_init: null\n")
    config = load_training_config(path)
    assert config.ddpg.obs_clip is None and config.ddpg.final_layer_init is None


# ---- the policy file -------------------------------------------------------


class _Space:
    def __init__(self, low, high):
        self.low, self.high = np.array(low), np.array(high)


class _FakeEnv:
    def __init__(self, low, high):
        self.action_space = _Space(low, high)
        self.spec = None


def test_policy_round_trip_gives_the_same_actions(tmp_path):
    agent = make_agent()
    with torch.no_grad():
        agent.actor.out.weight.normal_()  # make actions non-trivial
    path = save_policy(tmp_path / "p.pt", agent, _FakeEnv([-2, -1], [2, 3]), {"seed": 3})
    policy = load_policy(path)
    assert (policy.obs_dim, policy.act_dim, policy.metadata) == (3, 2, {"seed": 3})
    obs = np.random.default_rng(0).normal(size=(7, 3)) * 4
    np.testing.assert_allclose(policy.act(obs), agent.act(obs), rtol=0, atol=1e-12)
    single = policy.act(obs[0])
    assert single.shape == (2,) and single.dtype == np.float64
    with pytest.raises(PolicyFileError, match="policy expects observations of size 3, got 5"):
        policy.check_observation_size(5)


def test_bad_policy_files_raise_one_clear_error(tmp_path):
    with pytest.raises(PolicyFileError, match="not found"):
        load_policy(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(PolicyFileError, match="not a readable policy file"):
        load_policy(junk)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else"}, other)
    with pytest.raises(PolicyFileError, match="not a ballbot-drake policy file"):
        load_policy(other)
    good = save_policy(tmp_path / "good.pt", make_agent(), _FakeEnv([-2, -1], [2, 3]))
    data = torch.load(good, weights_only=True)
    del data["actor_state_dict"]
    torch.save(data, tmp_path / "nokey.pt")
    with pytest.raises(PolicyFileError, match="lacks the key"):
        load_policy(tmp_path / "nokey.pt")
    data = torch.load(good, weights_only=True)
    data["hidden_sizes"] = [16, 17]
    torch.save(data, tmp_path / "shape.pt")
    with pytest.raises(PolicyFileError, match="do not match its declared architecture"):
        load_policy(tmp_path / "shape.pt")


# ---- the actor blended across the wedge's edges (ddpg.wedge_blend) ---------


def test_wedge_blended_actor_is_the_diagrams_blend():
    """The agent's blended actor gives, for any observation, the residual the
    compound controller in the diagram computes (CanonicalFrame.act): the
    same actor, the same blend, including tilts on and beside the edges."""
    from ballbot_drake.policy import OBSERVATION_SCALE
    from ballbot_drake.symmetry import CanonicalFrame
    from ballbot_drake.training.wedge_actor import WedgeBlendedActor

    torch.manual_seed(3)
    actor = Actor(7, 2, [32, 32], layer_norm=True, final_layer_init=None)
    frame = CanonicalFrame([90.0, 210.0, 330.0], 120.0, blend_deg=5.0)
    blended = WedgeBlendedActor(actor, frame)

    def raw(physical_obs):  # the actor on a physical observation, in the wedge
        obs = torch.as_tensor(np.asarray(physical_obs) / OBSERVATION_SCALE, dtype=torch.float32)
        return actor(obs).detach().numpy().astype(float)

    rng = np.random.default_rng(0)
    alphas = np.concatenate([rng.uniform(0, 360, 40), [30, 90, 150, 91, 88.5, 33, 27.5, 210.2]])
    blended_any = 0
    for alpha in alphas:
        a = math.radians(alpha)
        beta = rng.uniform(0.05, 0.3)
        obs = np.concatenate([beta * np.array([math.cos(a), math.sin(a)]), rng.normal(0, 1, 2),
                              [0.01 * rng.normal()], rng.normal(0, 0.5, 2)])
        expected = frame.act(raw, obs)
        G, moved = frame.observation(obs)
        w, _ = frame.edge_blend(moved)
        blended_any += w > 0
        got = G.T @ blended(torch.as_tensor(moved / OBSERVATION_SCALE,
                                            dtype=torch.float32)).detach().numpy()
        np.testing.assert_allclose(got, expected, atol=2e-6, err_msg=f"alpha {alpha}")
    assert blended_any >= 8  # the edges were exercised
    # A batch gives the rows' actions, and the gradient reaches the actor.
    batch = torch.randn(16, 7)
    out = blended(batch)
    assert out.shape == (16, 2)
    np.testing.assert_allclose(out[3].detach().numpy(), blended(batch[3]).detach().numpy(),
                               atol=1e-6)
    out.sum().backward()
    assert actor.out.weight.grad is not None and actor.out.weight.grad.abs().sum() > 0


def test_agent_with_wedge_blend_acts_and_learns_through_the_blend():
    from ballbot_drake.symmetry import CanonicalFrame

    frame = CanonicalFrame([90.0, 210.0, 330.0], 120.0, blend_deg=5.0)
    config = DDPGConfig(hidden_sizes=[16, 16], batch_size=8, wedge_blend=True,
                        final_layer_init=None)
    agent = DDPG(7, 2, [-1, -1], [1, 1], config, np.random.default_rng(0),
                 canonical_frame=frame)
    # Every vector on the wedge's edge (the mirror line toward 90 deg): the
    # observation is its own mirror image, and so is the blended action.
    on_edge = np.array([0.0, 0.5, 0.0, 0.3, 0.01, 0.0, -0.4])
    action = agent.act_unit(on_edge)
    line = np.array([0.0, 1.0])
    assert abs(action @ np.array([1.0, 0.0])) < 1e-6 and abs(action @ line) > 0
    raw = agent.actor(torch.as_tensor(on_edge, dtype=torch.float32)).detach().numpy()
    assert not np.allclose(raw, action, atol=1e-4)  # the raw actor is not
    buf = ReplayBuffer(32, 7, 2, np.random.default_rng(1))
    for _ in range(32):
        buf.add(np.random.randn(7), np.random.uniform(-1, 1, 2), 0.1, np.random.randn(7), False)
    before = copy.deepcopy(agent.actor.state_dict())
    agent.update(buf.sample(8))
    assert any(not torch.equal(before[k], v) for k, v in agent.actor.state_dict().items())
    # Without a wedge (the robot's frame) the diagram applies the plain actor: so does the agent.
    plain = DDPG(7, 2, [-1, -1], [1, 1], config)
    assert plain.policy is plain.actor
