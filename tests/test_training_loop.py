"""The training loop on Pendulum-v1: it learns, it resumes exactly, it saves atomically."""

import csv
import json
import os
import shutil
import sys
import types
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from ballbot_drake import policy_file as policy_io
from ballbot_drake.allocator import find_library
from ballbot_drake.policy_file import load_policy
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.config import load_training_config
from ballbot_drake.training.ddpg import DDPG
from ballbot_drake.training.envs import make_env
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.evaluation import eval_episodes, evaluate
from ballbot_drake.training.loop import train

PENDULUM = Path(__file__).resolve().parents[1] / "training" / "configs" / "pendulum.yaml"

# Small and fast: Pendulum with two 32-unit layers, LayerNorm, OU noise,
# fractional (0.5) updates, critic burn-in -- every code path of the loop.
TINY = {
    "ddpg.hidden_sizes": [32, 32], "ddpg.layer_norm": True, "ddpg.critic_action_layer": 1,
    "ddpg.final_layer_init": 3e-3, "ddpg.batch_size": 32, "ddpg.buffer_size": 1000,
    "ddpg.learning_starts": 100, "ddpg.warmup_steps": 150, "ddpg.warmup": "uniform",
    "ddpg.noise_type": "ou", "ddpg.noise_sigma": 0.3, "ddpg.gradient_steps_per_env_step": 0.5,
    "ddpg.critic_burn_in_steps": 20, "ddpg.obs_clip": 5.0, "ddpg.critic_l2": 1e-5,
    "train.eval_every": 200, "train.eval_episodes": 1, "train.checkpoint_every": 200,
    "train.seed": 3,
}


def tiny_config(steps: int, **changes):
    return load_training_config(PENDULUM, {**TINY, "train.total_steps": steps, **changes})


def checkpoint_tensors(path: Path) -> dict:
    """Every tensor and number of a checkpoint, flattened, except the wall time."""
    data = read_checkpoint(path)
    data["counters"].pop("wall_time")
    out = {}

    def walk(prefix, value):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}/{k}", v)
        elif isinstance(value, (list, tuple)) and not prefix.startswith("/logs"):
            for i, v in enumerate(value):
                walk(f"{prefix}/{i}", v)
        else:
            out[prefix] = value

    walk("", {k: v for k, v in data.items() if k != "logs"})
    return out


def assert_same_checkpoint(a: Path, b: Path) -> None:
    ta, tb = checkpoint_tensors(a), checkpoint_tensors(b)
    assert ta.keys() == tb.keys()
    for key in ta:
        if isinstance(ta[key], torch.Tensor):
            assert torch.equal(ta[key], tb[key]), key
        elif isinstance(ta[key], float) and np.isnan(ta[key]):
            assert np.isnan(tb[key]), key
        else:
            assert ta[key] == tb[key], key


def test_resumed_run_continues_exactly_as_an_uninterrupted_one(tmp_path):
    # Pendulum episodes are 200 steps: the checkpoint at step 400 is at an
    # episode boundary, taken after 300 env steps of updates (every second
    # step after learning_starts 100), burn-in over, OU noise running.
    train(tiny_config(400), tmp_path / "a", progress=False)
    assert read_checkpoint(tmp_path / "a" / CHECKPOINT)["counters"]["step"] == 400
    shutil.copytree(tmp_path / "a", tmp_path / "a2")

    # The very next update: resume to 402 (one update at step 402) vs straight to 402.
    train(tiny_config(402), tmp_path / "a", resume=True, progress=False)
    train(tiny_config(402), tmp_path / "b", progress=False)
    assert_same_checkpoint(tmp_path / "a" / CHECKPOINT, tmp_path / "b" / CHECKPOINT)
    losses = read_checkpoint(tmp_path / "a" / CHECKPOINT)["losses"]
    assert losses == read_checkpoint(tmp_path / "b" / CHECKPOINT)["losses"]
    assert np.isfinite(losses["actor_loss"])

    # And a full further episode, with an evaluation and logs.
    train(tiny_config(600), tmp_path / "a2", resume=True, progress=False)
    train(tiny_config(600), tmp_path / "c", progress=False)
    assert_same_checkpoint(tmp_path / "a2" / CHECKPOINT, tmp_path / "c" / CHECKPOINT)

    def rows(path, drop=("wall_time", "steps_per_s")):
        with open(path) as f:
            return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]

    for name in ("progress.csv", "episodes.csv"):
        assert rows(tmp_path / "a2" / name) == rows(tmp_path / "c" / name)
    assert len(rows(tmp_path / "c" / "episodes.csv")) == 3
    assert [r["step"] for r in rows(tmp_path / "c" / "progress.csv")] == ["0", "200", "400",
                                                                         "600"]
    for name in ("policy.pt", "policy.json", "learning_curve.png", "best_policy.pt",
                 "best_policy.json"):
        assert (tmp_path / "c" / name).is_file()
    # best_policy.pt is the actor of the best evaluation so far.
    progress = rows(tmp_path / "c" / "progress.csv")
    best = max(progress, key=lambda r: float(r["eval_mean_return"]))
    meta = json.loads((tmp_path / "c" / "best_policy.json").read_text())
    assert meta["steps"] == int(best["step"])


def test_checkpoint_write_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    policy_io.atomic_torch_save({"step": 1}, path)
    before = path.read_bytes()

    def failing_save(obj, f):
        f.write(b"partial checkpoint bytes")
        raise OSError("disk full")

    monkeypatch.setattr(policy_io.torch, "save", failing_save)
    with pytest.raises(OSError, match="disk full"):
        policy_io.atomic_torch_save({"step": 2}, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.pt"]


def test_existing_run_is_not_overwritten_without_force(tmp_path):
    train(tiny_config(200, **{"train.eval_every": 1000}), tmp_path / "run", progress=False)
    before = (tmp_path / "run" / CHECKPOINT).read_bytes()
    with pytest.raises(TrainingError, match="--resume"):
        train(tiny_config(200), tmp_path / "run", progress=False)
    assert (tmp_path / "run" / CHECKPOINT).read_bytes() == before
    with pytest.raises(TrainingError, match="ddpg.tau"):
        train(tiny_config(400, **{"ddpg.tau": 0.5}), tmp_path / "run", resume=True,
              progress=False)
    with pytest.raises(TrainingError, match="already at step 200"):
        train(tiny_config(200), tmp_path / "run", resume=True, progress=False)
    assert (tmp_path / "run" / CHECKPOINT).read_bytes() == before


def test_keep_evaluated_actors_writes_each_evaluated_actor(tmp_path):
    run = tmp_path / "run"
    train(tiny_config(400, **{"train.keep_evaluated_actors": True}), run, progress=False)
    actors = sorted(p.name for p in (run / "actors").glob("*.pt"))
    assert actors == ["step_000000.pt", "step_000200.pt", "step_000400.pt"]
    # The last one is the final actor, and each one's JSON says its step.
    final = load_policy(run / "policy.pt").actor.state_dict()
    last = load_policy(run / "actors" / "step_000400.pt").actor.state_dict()
    assert all(torch.equal(final[k], last[k]) for k in final)
    for name in actors:
        meta = json.loads((run / "actors" / name.replace(".pt", ".json")).read_text())
        assert meta["steps"] == int(name[5:11])
    # --force clears them with the rest of the run.
    train(tiny_config(200, **{"train.eval_every": 1000}), run, force=True, progress=False)
    assert not (run / "actors").exists()


class _TiltEnv(gym.Wrapper):
    """Pendulum that offers a fixed evaluation set and reports "recovered"."""

    eval_reset_options = [{"tag": 0}, {"tag": 1}, {"tag": 2}]

    def reset(self, *, seed=None, options=None):
        self.last_options = options
        return self.env.reset(seed=seed)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info = {**info, "recovered": bool(obs[0] > 0.9)}
        return obs, reward, terminated, truncated, info


def test_evaluation_uses_the_envs_fixed_reset_options():
    env = _TiltEnv(gym.make("Pendulum-v1"))
    spec = eval_episodes(env, n_episodes=10, eval_seed=50)
    assert spec == [(50, {"tag": 0}), (51, {"tag": 1}), (52, {"tag": 2})]
    result = evaluate(lambda obs: np.zeros(1), env, spec)
    assert len(result.returns) == 3 and result.recovered_fraction is not None
    assert env.last_options == {"tag": 2}
    # Deterministic: the same initial states every time.
    assert evaluate(lambda obs: np.zeros(1), env, spec).returns == result.returns
    nan = evaluate(lambda obs: np.full(1, np.nan), env, spec)
    assert nan.nonfinite_episodes == 3 and nan.recovered_fraction is None
    plain = gym.make("Pendulum-v1")
    assert eval_episodes(plain, 4, 7) == [(7, None), (8, None), (9, None), (10, None)]
    assert evaluate(lambda obs: np.zeros(1), plain, [(7, None)]).recovered_fraction is None


def _eval_return(act, episodes) -> float:
    return evaluate(act, gym.make("Pendulum-v1"), episodes).mean_return


def test_short_pendulum_run_clearly_improves_on_the_untrained_actor(tmp_path):
    # 5,000 steps (25 episodes), learning from step 1000, [64, 64] networks.
    # The untrained actor (output near 0: almost no torque) scores about
    # -1050 on these eval seeds.  Measured with this budget for training seeds
    # 0-4: -100 to -140 after training, an improvement of 900 or more.  The
    # eval set is fixed, so an unchanged policy would show no improvement at
    # all; 500 leaves a wide margin for other seeds and platforms.
    config = load_training_config(PENDULUM, {
        "ddpg.hidden_sizes": [64, 64], "ddpg.batch_size": 128, "ddpg.learning_starts": 1000,
        "ddpg.warmup_steps": 1000, "ddpg.final_layer_init": 3e-3,
        "train.total_steps": 5000, "train.eval_every": 5000, "train.eval_episodes": 5,
        "train.seed": 0,
    })
    episodes = eval_episodes(gym.make("Pendulum-v1"), 5, config.train.eval_seed)
    torch.manual_seed(config.train.seed)
    untrained = DDPG(3, 1, [-2.0], [2.0], config.ddpg)  # the run's initial actor
    before = _eval_return(lambda o: untrained.act(o), episodes)
    result = train(config, tmp_path / "run", progress=False)
    after = _eval_return(load_policy(tmp_path / "run" / "policy.pt").act, episodes)
    assert after == pytest.approx(result.final_eval.mean_return)
    assert after > before + 500, (before, after)


def test_environments_ddpg_cannot_use_give_clear_errors(monkeypatch):
    with pytest.raises(TrainingError, match="unknown environment id 'Nope-v0'"):
        make_env("Nope-v0")
    with pytest.raises(TrainingError, match="Discrete action space; DDPG needs a Box"):
        make_env("CartPole-v1")
    monkeypatch.setitem(sys.modules, "ballbot_drake.gym_env", None)  # import fails
    with pytest.raises(TrainingError, match="needs ballbot_drake.gym_env, which failed"):
        make_env("BallbotRecovery-v0")


def test_tensorboard_is_used_when_it_imports(tmp_path, monkeypatch):
    written = []

    class FakeWriter:
        def __init__(self, log_dir):
            self.log_dir = log_dir

        def add_scalar(self, tag, value, step):
            written.append((tag, step))

        def close(self):
            written.append(("closed", None))

    module = types.ModuleType("torch.utils.tensorboard")
    module.SummaryWriter = FakeWriter
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", module)
    train(tiny_config(200), tmp_path / "run", progress=False)
    assert ("progress/eval_mean_return", 200) in written and ("train/return", 200) in written
    assert written[-1] == ("closed", None)


def ballbot_config(total_steps: int):
    fixture = Path(__file__).parent / "fixtures" / "fast_env.yaml"
    return load_training_config(
        PENDULUM.parent / "paper.yaml",
        {"env_config": str(fixture), "train.total_steps": total_steps,
         "ddpg.warmup_steps": 50, "ddpg.learning_starts": 50,
         "ddpg.critic_burn_in_steps": 10, "train.eval_every": 100,
         "train.checkpoint_every": 100, "train.seed": 3})


def test_short_ballbot_run_checkpoints_and_resumes_exactly(tmp_path):
    """A few hundred steps on BallbotRecovery-v0 (1 s episodes of 50 steps)."""
    train(ballbot_config(100), tmp_path / "a", progress=False)
    assert read_checkpoint(tmp_path / "a" / CHECKPOINT)["counters"]["step"] == 100
    # Resume for two more steps (one update) against running straight there.
    train(ballbot_config(102), tmp_path / "a", resume=True, progress=False)
    train(ballbot_config(102), tmp_path / "b", progress=False)
    assert_same_checkpoint(tmp_path / "a" / CHECKPOINT, tmp_path / "b" / CHECKPOINT)
    losses = read_checkpoint(tmp_path / "a" / CHECKPOINT)["losses"]
    assert np.isfinite(losses["actor_loss"])
    assert losses == read_checkpoint(tmp_path / "b" / CHECKPOINT)["losses"]
    # Episodes logged with the env's outcome, and a policy that loads.
    with open(tmp_path / "b" / "episodes.csv") as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) >= 2 and {"recovered", "fell"} <= set(episodes[0])
    policy = load_policy(tmp_path / "b" / "policy.pt")
    assert policy.obs_dim == 7 and policy.env_id == "BallbotRecovery-v0"


def test_async_env_run_resumes_exactly_and_learns_from_the_same_data(tmp_path, monkeypatch):
    """train.async_env: the env steps in its own process while the agent learns
    (here with paper_fast.yaml's other speed options too).  The env process
    starts without the preload make test gives the tests themselves, so that
    it runs with the allocator the config names."""
    monkeypatch.delenv("LD_PRELOAD", raising=False)
    def cfg(n):
        config = ballbot_config(n)
        config.train.async_env = True
        config.train.pin_cpus = True
        config.train.env_allocator = "tcmalloc"  # where installed (else a warning)
        config.ddpg.fused_adam = True
        config.ddpg.explicit_backward = True
        config.ddpg.wedge_blend = False  # as paper_fast.yaml: it needs the loop's own env
        return config

    affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    train(cfg(100), tmp_path / "a", progress=False)
    if affinity is not None:  # pin_cpus gives the loop's CPUs back at the end
        assert os.sched_getaffinity(0) == affinity
    train(cfg(102), tmp_path / "a", resume=True, progress=False)
    train(cfg(102), tmp_path / "b", progress=False)
    assert_same_checkpoint(tmp_path / "a" / CHECKPOINT, tmp_path / "b" / CHECKPOINT)
    meta = json.loads((tmp_path / "b" / "policy.json").read_text())
    assert meta["env_allocator"] == ("tcmalloc" if find_library("tcmalloc") else "system")
    # The transitions are the sequential loop's (whose simulation runs with
    # this process's malloc): the warm-up (50 steps, across an episode's end,
    # where the env process drops the act sent ahead) bit for bit; then the
    # initial actor (the critic burns in for 10 updates, 20 steps), which acts
    # in the env process in NumPy, so to float32 rounding.
    # Only the updates lag one transition behind.  (The async run of 102
    # steps above stands for one of 60: its first 60 transitions are those of
    # a shorter run, which ends, checkpoints and evaluates after them.)
    train(ballbot_config(60), tmp_path / "s", progress=False)
    s = read_checkpoint(tmp_path / "s" / CHECKPOINT)["buffer"]
    p = read_checkpoint(tmp_path / "b" / CHECKPOINT)["buffer"]
    for key in ("obs", "actions", "rewards", "next_obs"):
        assert torch.equal(s[key][:50], p[key][:50]), key
        torch.testing.assert_close(p[key][50:60], s[key][50:60], rtol=0, atol=1e-5)
    assert not torch.equal(p["actions"][50:60], p["actions"][40:50])  # the actor's now


def test_async_env_uniform_warmup_and_ou_noise_keep_the_sequential_draws(tmp_path):
    """Uniform warm-up actions (the action space's generator) and OU noise,
    across Pendulum's 200-step truncation, where the act sent ahead is dropped
    and its draws taken back: the same transitions as the sequential loop.
    learning_starts 0: the async loop's first update waits for a transition."""
    changes = {"ddpg.warmup": "uniform", "ddpg.warmup_steps": 260, "ddpg.learning_starts": 0,
               "ddpg.noise_type": "ou", "train.eval_every": 1000}
    train(tiny_config(260, **changes), tmp_path / "s", progress=False)
    train(tiny_config(260, **changes, **{"train.async_env": True}), tmp_path / "p",
          progress=False)
    s = read_checkpoint(tmp_path / "s" / CHECKPOINT)
    p = read_checkpoint(tmp_path / "p" / CHECKPOINT)
    for key in ("obs", "actions", "rewards", "next_obs", "terminated"):
        assert torch.equal(s["buffer"][key], p["buffer"][key]), key
    assert s["rng"]["action_space"] == p["rng"]["action_space"]
    assert s["agent"]["noise"]["rng"] == p["agent"]["noise"]["rng"]
    assert s["agent"]["n_updates"] == p["agent"]["n_updates"] + 1  # one transition behind
