"""The map-aligned task, the curriculum at the policy's edge, the noise schedule
(issue 30): the reward is the map's verdict, the curriculum draws near the
edge and resumes exactly, sigma follows its steps."""

import copy
import csv
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from ballbot_drake.gym_env import BallbotRecoveryEnv
from ballbot_drake.maps import cell_from_episode
from ballbot_drake.params import load_config
from ballbot_drake.policy import load_policy
from ballbot_drake.recovery import EpisodeRunner
from ballbot_drake.training.checkpoints import CHECKPOINT, read_checkpoint
from ballbot_drake.training.config import CurriculumConfig, load_training_config
from ballbot_drake.training.curriculum import Curriculum, edge_from_outcomes
from ballbot_drake.training.ddpg import DDPG
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.loop import train
from ballbot_drake.training.noise import plan_action, scheduled_sigma
from ballbot_drake.typed_yaml import ConfigError

CONFIGS = Path(__file__).resolve().parents[1] / "training" / "configs"
VERDICT = {"recovered": 1.0, "fell": -1.0, "not_settled": 0.0}

# As tests/test_training_loop.py's: a tiny DDPG on Pendulum, OU noise.
TINY = {
    "ddpg.hidden_sizes": [32, 32], "ddpg.batch_size": 32, "ddpg.buffer_size": 1000,
    "ddpg.learning_starts": 100, "ddpg.warmup_steps": 150, "ddpg.warmup": "uniform",
    "ddpg.noise_type": "ou", "ddpg.noise_sigma": 0.3, "ddpg.critic_burn_in_steps": 20,
    "train.eval_every": 200, "train.eval_episodes": 1, "train.checkpoint_every": 200,
    "train.seed": 3,
}


def tiny_config(steps: int, **changes):
    return load_training_config(CONFIGS / "pendulum.yaml",
                                {**TINY, "train.total_steps": steps, **changes})


def flat(value, prefix=""):
    """Every tensor and number of a checkpoint (its logs and wall time left out)."""
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if prefix == "" and k == "logs" or k == "wall_time":
                continue
            out.update(flat(v, f"{prefix}/{k}"))
        return out
    if isinstance(value, (list, tuple)):
        out = {}
        for i, v in enumerate(value):
            out.update(flat(v, f"{prefix}/{i}"))
        return out
    return {prefix: value}


def assert_same_checkpoint(a: Path, b: Path) -> None:
    fa, fb = flat(read_checkpoint(a)), flat(read_checkpoint(b))
    assert fa.keys() == fb.keys()
    for key, value in fa.items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value, fb[key]), key
        elif isinstance(value, float) and math.isnan(value):
            assert math.isnan(fb[key]), key
        else:
            assert value == fb[key], key


# ---- the map task ------------------------------------------------------------


def test_map_reward_is_the_maps_verdict(tmp_path, random_policy):
    """0.4 s episodes: recovered (upright at the end), neither (still tilted)
    and fell; the return (without shaping) is +1 / 0 / -1 as the map's cell,
    run by the compound controller in the diagram with the same policy."""
    config = load_config()
    config.episode.duration = 0.4
    env = BallbotRecoveryEnv(config, task="map", tilt_cost=0.0)
    shaped = BallbotRecoveryEnv(config, task="map", tilt_cost=2.0, fall_cost=3.0,
                                success_reward=0.5)
    policy = load_policy(random_policy(tmp_path / "p.pt", env, scale=0.05))
    map_config = copy.deepcopy(config)
    map_config.controller.residual_wedge_blend_deg = 0.0  # the gym env does not blend
    runner = EpisodeRunner(map_config, "compound", policy)
    dt, duration = config.controller.residual_period, config.episode.duration
    outcomes = set()
    for alpha, beta in ((210.0, 2.0), (210.0, 8.0), (0.0, 25.0)):
        cell = cell_from_episode(runner.run(alpha, beta, duration, stop_when_settled=True))
        outcomes.add(cell.outcome)
        returns = []
        for e in (env, shaped):
            obs, _ = e.reset(options={"alpha_deg": alpha, "beta_deg": beta})
            total, shaping = 0.0, 0.0
            while True:
                obs, reward, terminated, truncated, info = e.step(policy.act(obs))
                total += reward
                shaping -= 2.0 * math.radians(info["tilt_deg"]) * dt / duration
                if terminated or truncated:
                    break
            returns.append((total, shaping, info))
        (plain, _, info), (total, shaping, _) = returns
        assert plain == VERDICT[cell.outcome], (alpha, beta, cell.outcome)
        assert info["recovered"] == cell.recovered and info["fell"] == (cell.outcome == "fell")
        terminal = {"recovered": 0.5, "fell": -3.0, "not_settled": 0.0}[cell.outcome]
        assert total == pytest.approx(terminal + shaping, abs=1e-9)
    assert outcomes == set(VERDICT)  # each verdict once


def test_nan_action_costs_a_fall():
    config = load_config()
    config.episode.duration = 0.2
    env = BallbotRecoveryEnv(config, task="map", fall_cost=2.0)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.array([np.nan, 0.0]))
    assert terminated and info["fell"] and reward == -2.0


def test_unknown_tasks_raise():
    with pytest.raises(ValueError, match="unknown task 'mapp'"):
        BallbotRecoveryEnv(task="mapp")  # before anything is built
    with pytest.raises(ConfigError, match="'task.name' must be one of"):
        load_training_config(None, {"task.name": "mapp"})
    with pytest.raises(ConfigError, match="task.fall_cost"):
        load_training_config(None, {"task.fall_cost": -1.0})
    with pytest.raises(ConfigError, match="task.name"):  # a Ballbot task
        load_training_config(CONFIGS / "pendulum.yaml", {"task.name": "map"})
    with pytest.raises(ConfigError, match="curriculum.enabled"):
        load_training_config(CONFIGS / "pendulum.yaml", {"curriculum.enabled": True})


def test_shipped_task_configs_load():
    authors = load_training_config(CONFIGS / "paper_authors.yaml")
    assert authors.task.name == "paper" and authors.ddpg.noise_type == "ou"
    assert authors.ddpg.noise_schedule[0] == [150_000, 0.1]
    env = load_config(authors.env_config)
    assert env.gym.reward_constant == 0.35
    assert round(env.episode.duration / env.controller.residual_period) == 100
    mapped = load_training_config(CONFIGS / "map_task.yaml")
    assert mapped.task.name == "map" and mapped.curriculum.enabled
    for alg in ("td3", "sac"):
        assert load_training_config(CONFIGS / "map_task.yaml", {"algorithm": alg}).algorithm == alg
    # The default stays the paper's task, without a curriculum.
    paper = load_training_config(CONFIGS / "paper.yaml")
    assert paper.task.name == "paper" and not paper.curriculum.enabled
    assert not paper.ddpg.noise_schedule


# ---- the curriculum ------------------------------------------------------------


def eval_set(alphas, betas):
    return [(10 + i, {"alpha_deg": a, "beta_deg": b})
            for i, (b, a) in enumerate((b, a) for b in betas for a in alphas)]


def test_edge_from_an_evaluation():
    pairs = [(8.0, True), (11.0, True), (13.0, False), (15.0, True)]
    assert edge_from_outcomes(pairs, 2.0, 1.0, 30.0) == 12.0  # 15 past the first failure
    assert edge_from_outcomes([(8.0, True), (11.0, True)], 2.0, 1.0, 30.0) == 13.0
    assert edge_from_outcomes([(8.0, False), (11.0, True)], 2.0, 1.0, 30.0) == 6.0
    assert edge_from_outcomes([(8.0, False)], 2.0, 7.0, 30.0) == 7.0  # clipped


def test_curriculum_draws_near_each_directions_edge_and_round_trips():
    config = CurriculumConfig(enabled=True, half_width_deg=1.5, beta_range_deg=[1.0, 30.0])
    cur = Curriculum(config, eval_set([0.0, 90.0, 180.0, 270.0], [8.0, 12.0, 16.0]), seed=4)
    assert cur.alphas == [0.0, 90.0, 180.0, 270.0] and cur.edges == [11.0] * 4
    outcomes = [(o, o["beta_deg"] < limit)
                for _, o in eval_set([0.0, 90.0, 180.0, 270.0], [8.0, 12.0, 16.0])
                for limit in [{0.0: 10.0, 90.0: 14.0, 180.0: 20.0, 270.0: 5.0}[o["alpha_deg"]]]]
    cur.update(outcomes)
    assert cur.edges == [10.0, 14.0, 17.5, 6.5]
    draws = [cur.reset_options(k) for k in range(400)]
    for d in draws:
        edge = cur.edges[cur.bin_of(d["alpha_deg"])]
        assert 0.0 <= d["alpha_deg"] < 360.0 and abs(d["beta_deg"] - edge) <= 1.5
    assert {cur.bin_of(d["alpha_deg"]) for d in draws} == {0, 1, 2, 3}
    assert cur.bin_of(350.0) == 0 and cur.bin_of(136.0) == 2
    # Episode k's draw is its own (any loop, any worker, any order).
    assert cur.reset_options(7) == draws[7]
    # The state round-trips; it is all a resumed run needs.
    other = Curriculum(config, eval_set([0.0, 90.0, 180.0, 270.0], [8.0]), seed=4)
    other.load_state_dict(cur.state_dict())
    assert [other.reset_options(k) for k in range(50)] == draws[:50]
    with pytest.raises(TrainingError, match="directions"):
        Curriculum(config, eval_set([0.0, 120.0], [8.0]), 4).load_state_dict(cur.state_dict())
    # base_fraction: that share from the env's own draw (None: no options).
    half = Curriculum(CurriculumConfig(enabled=True, base_fraction=0.5),
                      eval_set([0.0], [8.0]), 4)
    share = np.mean([half.reset_options(k) is None for k in range(400)])
    assert 0.4 < share < 0.6
    with pytest.raises(TrainingError, match="eval_reset_options"):
        Curriculum(config, [(0, None)], 4)


def curriculum_config(tmp_path: Path, total_steps: int, **changes):
    env = tmp_path / "env.yaml"
    env.write_text("episode:\n  duration: 1.0\ngym:\n  eval_alphas_deg: [0.0]\n"
                   "  eval_betas_deg: [8.0, 16.0]\n")
    return load_training_config(CONFIGS / "map_task.yaml", {
        "env_config": str(env), "train.total_steps": total_steps,
        "ddpg.warmup_steps": 50, "ddpg.learning_starts": 50,
        "ddpg.critic_burn_in_steps": 10, "train.eval_every": 100,
        "train.checkpoint_every": 100, "train.seed": 3, **changes})


def episode_rows(run: Path) -> list[dict]:
    with open(run / "episodes.csv") as f:
        return list(csv.DictReader(f))


def test_map_task_with_curriculum_resumes_exactly(tmp_path):
    """The resume test of test_training_loop.py on map_task.yaml (1 s episodes):
    resumed from a checkpoint at an episode's end (E, before the evaluation at
    step 100, which moves the edges), the run is the uninterrupted one."""
    train(curriculum_config(tmp_path, 120), tmp_path / "b", progress=False)
    rows = episode_rows(tmp_path / "b")
    ends = [int(r["step"]) for r in rows if 50 < int(r["step"]) < 100]
    assert ends, rows
    train(curriculum_config(tmp_path, ends[-1]), tmp_path / "a", progress=False)
    saved = read_checkpoint(tmp_path / "a" / CHECKPOINT)
    assert saved["counters"]["step"] == ends[-1] and saved["curriculum"]["updates"] == 1
    train(curriculum_config(tmp_path, 120), tmp_path / "a", resume=True, progress=False)
    assert read_checkpoint(tmp_path / "b" / CHECKPOINT)["curriculum"]["updates"] == 2
    assert_same_checkpoint(tmp_path / "a" / CHECKPOINT, tmp_path / "b" / CHECKPOINT)
    assert episode_rows(tmp_path / "a") == rows
    # The episodes start where the curriculum says (base_fraction 0.2: or the env's draw).
    edges = read_checkpoint(tmp_path / "b" / CHECKPOINT)["curriculum"]["edges"]
    g = load_config(curriculum_config(tmp_path, 1).env_config).gym
    for row in rows:
        beta = float(row["beta_deg"])
        near = min(abs(beta - e) for e in edges) <= 2.0
        assert near or g.reset_beta_min_deg <= beta <= g.reset_beta_max_deg
        assert float(row["return"]) < 1.0  # the map task's scale, not 0.7 a step
    # A task is kept on resume (the replay buffer holds its rewards).
    with pytest.raises(TrainingError, match="task.fall_cost"):
        train(curriculum_config(tmp_path, 200, **{"task.fall_cost": 2.0}), tmp_path / "a",
              resume=True, progress=False)


def test_curriculum_on_env_workers_draws_the_same_starts(tmp_path):
    """The worker loop resets episode k with the curriculum's start for k, as
    the single-env loop does (90 steps: the edges of the step-0 evaluation)."""
    changes = {"curriculum.base_fraction": 0.0, "ddpg.wedge_blend": False}
    config = curriculum_config(tmp_path, 90, **changes)
    train(config, tmp_path / "s", progress=False)
    train(curriculum_config(tmp_path, 90, **changes, **{"train.env_workers": 2}),
          tmp_path / "w", progress=False)
    cur = Curriculum(config.curriculum, eval_set([0.0], [8.0, 16.0]), seed=3)
    cur.load_state_dict(read_checkpoint(tmp_path / "s" / CHECKPOINT)["curriculum"])
    assert read_checkpoint(tmp_path / "w" / CHECKPOINT)["curriculum"] == cur.state_dict()
    starts = [cur.reset_options(k) for k in range(20)]
    single = [{"alpha_deg": float(r["alpha_deg"]), "beta_deg": float(r["beta_deg"])}
              for r in episode_rows(tmp_path / "s")]
    assert len(single) >= 2 and single == starts[:len(single)]  # in order
    workers = [{"alpha_deg": float(r["alpha_deg"]), "beta_deg": float(r["beta_deg"])}
               for r in episode_rows(tmp_path / "w")]
    assert len(workers) >= 2 and all(w in starts for w in workers)


# ---- the noise schedule ------------------------------------------------------------


def test_noise_schedule_sets_sigma_by_the_step():
    schedule = [[150_000, 0.1], [300_000, 0.05], [750_000, 0.0]]
    assert [scheduled_sigma(0.3, schedule, s) for s in (0, 149_999, 150_000, 299_999,
                                                         300_000, 10**6)] == [
        0.3, 0.3, 0.1, 0.1, 0.05, 0.0]
    assert scheduled_sigma(0.2, [], 10**6) == 0.2
    config = load_training_config(CONFIGS / "paper_authors.yaml", {"ddpg.noise_sigma": 0.3})
    agent = DDPG(7, 2, -np.ones(2), np.ones(2), config.ddpg,
                 noise_rng=np.random.default_rng(0))
    for step, sigma in ((0, 0.3), (150_000, 0.1), (450_000, 0.03), (600_000, 0.01),
                        (800_000, 0.0)):
        plan_action(agent, step, agent.noise, lambda: np.zeros(2))
        assert agent.noise.sigma == sigma
    with pytest.raises(ConfigError, match="increasing"):
        load_training_config(None, {"ddpg.noise_schedule": [[10, 0.1], [5, 0.0]]})
    with pytest.raises(ConfigError, match="pairs"):
        load_training_config(None, {"td3.noise_schedule": [[10, 0.1, 3]]})


def test_noise_schedule_resumes_exactly(tmp_path):
    """Pendulum, OU noise whose sigma changes at 300 and 401: resumed at 400."""
    schedule = {"ddpg.noise_schedule": [[300, 0.1], [401, 0.05]]}
    train(tiny_config(400, **schedule), tmp_path / "a", progress=False)
    train(tiny_config(402, **schedule), tmp_path / "a", resume=True, progress=False)
    train(tiny_config(402, **schedule), tmp_path / "b", progress=False)
    assert_same_checkpoint(tmp_path / "a" / CHECKPOINT, tmp_path / "b" / CHECKPOINT)
    # ... and the schedule acts: not the run without it.
    train(tiny_config(402), tmp_path / "c", progress=False)
    a = read_checkpoint(tmp_path / "b" / CHECKPOINT)["buffer"]["actions"]
    c = read_checkpoint(tmp_path / "c" / CHECKPOINT)["buffer"]["actions"]
    assert not np.array_equal(a[300:400].numpy(), c[300:400].numpy())
    assert np.array_equal(a[:300].numpy(), c[:300].numpy())  # before: the same
