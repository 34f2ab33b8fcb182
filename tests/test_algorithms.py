"""Learning algorithms as components: one written to the OffPolicyAlgorithm
protocol here, registered by name, trains through the same loops, replay
buffer, checkpoints and policy files as DDPG."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from ballbot_drake.cli import main
from ballbot_drake.networks import Actor
from ballbot_drake.params import ConfigError
from ballbot_drake.policy_file import load_policy
from ballbot_drake.training.algorithms import ALGORITHMS
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.config import load_training_config
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.loop import train
from ballbot_drake.training.off_policy import OffPolicyAlgorithm

PENDULUM = Path(__file__).resolve().parents[1] / "training" / "configs" / "pendulum.yaml"
SMALL = {"ddpg.hidden_sizes": [16, 16], "ddpg.batch_size": 16, "ddpg.buffer_size": 1000,
         "ddpg.learning_starts": 100, "ddpg.warmup_steps": 100, "train.eval_every": 200,
         "train.eval_episodes": 1, "train.checkpoint_every": 10**6, "train.total_steps": 400}


class Imitation(OffPolicyAlgorithm):
    """A toy: the actor regresses on the buffer's actions (one SGD step an
    update); the DDPG section's loop fields drive it."""

    config_section = "ddpg"

    def __init__(self, obs_dim, act_dim, action_low, action_high, config, noise_rng=None,
                 canonical_frame=None):
        super().__init__(obs_dim, act_dim, action_low, action_high, config, noise_rng,
                         canonical_frame)
        self.actor = Actor(obs_dim, act_dim, config.hidden_sizes, config.layer_norm,
                           config.obs_clip, None)
        self.policy = self.applied(self.actor)
        self.optimizer = torch.optim.SGD(self.actor.parameters(), lr=1e-2)
        self.noise = self.make_noise(noise_rng or np.random.default_rng())
        self.n_updates = self.actor_version = 0

    def update(self, batch):
        loss = (self.actor(batch.obs) - batch.actions).square().mean()
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        self.n_updates += 1
        self.actor_version += 1
        return {"imitation_loss": loss.item()}

    def state_dict(self):
        return {"actor": self.actor.state_dict(), "optimizer": self.optimizer.state_dict(),
                "noise": self.noise.state_dict(), "n_updates": self.n_updates}

    def load_state_dict(self, state):
        self.actor.load_state_dict(state["actor"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.noise.load_state_dict(state["noise"])
        self.n_updates = int(state["n_updates"])
        self.actor_version += 1


@pytest.fixture
def imitation(monkeypatch):
    monkeypatch.setitem(ALGORITHMS, "imitation", Imitation)


@pytest.mark.parametrize("mode", [{}, {"train.async_env": True}, {"train.env_workers": 1}],
                         ids=["sync", "async_env", "env_workers"])
def test_a_registered_algorithm_trains_through_each_loop(tmp_path, imitation, mode):
    config = load_training_config(PENDULUM, {**SMALL, "algorithm": "imitation", **mode})
    result = train(config, tmp_path / "run", progress=False)
    assert result.steps == 400 and "imitation_loss" in result.losses
    saved = read_checkpoint(tmp_path / "run" / CHECKPOINT)
    assert saved["config"]["algorithm"] == "imitation"
    assert saved["agent"]["n_updates"] == 300  # one an env step after step 100
    policy = load_policy(tmp_path / "run" / "policy.pt")
    assert policy.metadata["config"]["algorithm"] == "imitation"
    for name, tensor in saved["agent"]["actor"].items():
        assert torch.equal(policy.actor.state_dict()[name], tensor), name
    progress = (tmp_path / "run" / "progress.csv").read_text().splitlines()
    assert "imitation_loss" in progress[0] and len(progress) == 1 + 3  # steps 0, 200, 400
    meta = json.loads((tmp_path / "run" / "policy.json").read_text())
    assert meta["config"]["algorithm"] == "imitation"


def test_the_algorithm_is_a_config_field_checked_against_the_registry():
    assert load_training_config(PENDULUM).algorithm == "ddpg"
    with pytest.raises(ConfigError, match="config field 'algorithm' must be one of"):
        load_training_config(PENDULUM, {"algorithm": "td4"})


def test_a_resumed_run_keeps_its_algorithm(tmp_path, imitation):
    config = load_training_config(PENDULUM, {**SMALL, "train.total_steps": 200})
    train(config, tmp_path / "run", progress=False)
    other = load_training_config(PENDULUM, {**SMALL, "algorithm": "imitation"})
    with pytest.raises(TrainingError, match="algorithm 'imitation' differs"):
        train(other, tmp_path / "run", resume=True, progress=False)


def test_the_train_command_takes_the_algorithm(tmp_path, capsys, imitation):
    out = tmp_path / "run"
    args = ["train", "--config", str(PENDULUM), "--out", str(out), "--steps", "200",
            "--no-progress", *[f"--set={k}={json.dumps(v)}" for k, v in SMALL.items()
                               if k != "train.total_steps"]]
    assert main([*args, "--algorithm", "nope"]) == 2
    assert "config field 'algorithm' must be one of" in capsys.readouterr().err
    assert main([*args, "--algorithm", "imitation"]) == 0
    assert read_checkpoint(out / CHECKPOINT)["config"]["algorithm"] == "imitation"
