"""Our DDPG, TD3 or SAC against Stable-Baselines3's on Pendulum-v1, same budget and settings.

Both train for 20,000 steps with the hyperparameters of
training/configs/pendulum.yaml (rl-baselines3-zoo's Pendulum-v1 entry for
DDPG, which both libraries express identically: net [400, 300] for actor and
critic, the action entering the critic at its input, lr 1e-3, batch 256,
buffer 200,000, gamma 0.98, tau 0.005, 10,000 uniform warm-up steps, then
Gaussian noise sigma 0.1 on the normalised action, one update per step).
Each is then evaluated deterministically on the same 10 episodes (reset
seeds eval_seed + i).  Wall time is that of training alone; ours includes the
loop's final evaluation and its checkpoint/log writing, SB3's has neither.

    python benchmarks/pendulum_vs_sb3.py [--algorithm ddpg|td3|sac] [--seeds 0 1 2]
        [--steps 20000] [--only ours|sb3]

Ours must reach a mean evaluation return of -200 or better; SB3's zoo reports
-152 +- 94 at 20k steps.

``--algorithm td3`` and ``--algorithm sac`` do the same with
training/configs/pendulum_td3.yaml and pendulum_sac.yaml (the zoo's
Pendulum-v1 entries for TD3 and SAC, 20,000 steps each; for TD3 the same
values as DDPG's plus TD3's defaults: policy delay 2, target noise 0.2
clipped at 0.5; for SAC lr 1e-3 and SB3's defaults: net [256, 256], batch
256, buffer 1e6, gamma 0.99, tau 0.005, 100 learning_starts, a learned
temperature toward entropy -1).  The zoo's benchmark.md reports, at 20k
steps, TD3 -151.9 +- 90.2 and SAC -157.0 +- 88.7.  SB3's SAC takes uniform
random actions for its first 100 steps, ours its untrained policy's.
"""

import argparse
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from ballbot_drake.policy_file import load_policy
from ballbot_drake.training.config import load_training_config
from ballbot_drake.training.evaluation import evaluate
from ballbot_drake.training.loop import train as train_ours

CONFIGS = Path(__file__).resolve().parents[1] / "training" / "configs"
CONFIG = CONFIGS / "pendulum.yaml"
CONFIG_OF = {"ddpg": CONFIG, "td3": CONFIGS / "pendulum_td3.yaml",
             "sac": CONFIGS / "pendulum_sac.yaml"}
# rl-baselines3-zoo benchmark.md, Pendulum-v1 at 20k steps: mean +- std reward
ZOO = {"ddpg": "-152.1 +- 94.3", "td3": "-151.9 +- 90.2", "sac": "-157.0 +- 88.7"}


def run_ours(config, seed: int, out_dir: Path):
    config.train.seed = seed
    config.train.eval_every = config.train.total_steps  # one evaluation, at the end
    start = time.perf_counter()
    train_ours(config, out_dir / f"ours_seed{seed}", progress=False)
    wall = time.perf_counter() - start
    policy = load_policy(out_dir / f"ours_seed{seed}" / "policy.pt")
    return policy.act, wall


def run_sb3(config, seed: int):
    if config.algorithm == "td3":
        return run_sb3_td3(config, seed)
    if config.algorithm == "sac":
        return run_sb3_sac(config, seed)
    from stable_baselines3 import DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    d = config.ddpg
    assert d.actor_lr == d.critic_lr and d.noise_type == "gaussian" and d.warmup == "uniform"
    assert d.warmup_steps == d.learning_starts and d.gradient_steps_per_env_step == 1.0
    assert not d.layer_norm and d.critic_action_layer == 0 and d.obs_clip is None
    assert d.critic_l2 == 0 and d.final_layer_init is None and d.critic_burn_in_steps == 0
    env = gym.make(config.env_id)
    act_dim = env.action_space.shape[0]
    model = DDPG(
        "MlpPolicy", env,
        learning_rate=d.actor_lr, buffer_size=d.buffer_size, learning_starts=d.learning_starts,
        batch_size=d.batch_size, tau=d.tau, gamma=d.gamma, train_freq=1, gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(act_dim), d.noise_sigma * np.ones(act_dim)),
        policy_kwargs={"net_arch": list(d.hidden_sizes)},
        seed=seed, device="cpu", verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=config.train.total_steps)
    wall = time.perf_counter() - start
    return (lambda obs: model.predict(obs, deterministic=True)[0]), wall


def _learn(model, config):
    start = time.perf_counter()
    model.learn(total_timesteps=config.train.total_steps)
    wall = time.perf_counter() - start
    return (lambda obs: model.predict(obs, deterministic=True)[0]), wall


def run_sb3_td3(config, seed: int):
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    d = config.td3
    assert d.actor_lr == d.critic_lr and d.noise_type == "gaussian" and d.warmup == "uniform"
    assert d.warmup_steps == d.learning_starts and d.gradient_steps_per_env_step == 1.0
    assert not d.layer_norm and d.critic_action_layer == 0 and d.obs_clip is None
    assert d.final_layer_init is None
    env = gym.make(config.env_id)
    act_dim = env.action_space.shape[0]
    model = TD3(
        "MlpPolicy", env,
        learning_rate=d.actor_lr, buffer_size=d.buffer_size, learning_starts=d.learning_starts,
        batch_size=d.batch_size, tau=d.tau, gamma=d.gamma, train_freq=1, gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(act_dim), d.noise_sigma * np.ones(act_dim)),
        policy_delay=d.policy_delay, target_policy_noise=d.target_policy_noise,
        target_noise_clip=d.target_noise_clip,
        policy_kwargs={"net_arch": list(d.hidden_sizes)},
        seed=seed, device="cpu", verbose=0,
    )
    return _learn(model, config)


def run_sb3_sac(config, seed: int):
    from stable_baselines3 import SAC

    d = config.sac
    assert d.actor_lr == d.critic_lr and d.gradient_steps_per_env_step == 1.0
    assert not d.layer_norm and d.critic_action_layer == 0 and d.obs_clip is None
    assert d.final_layer_init is None
    env = gym.make(config.env_id)
    model = SAC(
        "MlpPolicy", env,
        learning_rate=d.actor_lr, buffer_size=d.buffer_size, learning_starts=d.learning_starts,
        batch_size=d.batch_size, tau=d.tau, gamma=d.gamma, train_freq=1, gradient_steps=1,
        ent_coef=f"auto_{d.ent_coef}" if d.learn_ent_coef else d.ent_coef,
        target_entropy="auto" if d.target_entropy is None else d.target_entropy,
        target_update_interval=d.target_update_interval,
        policy_kwargs={"net_arch": list(d.hidden_sizes)},
        seed=seed, device="cpu", verbose=0,
    )
    return _learn(model, config)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--only", choices=("ours", "sb3"))
    parser.add_argument("--algorithm", choices=tuple(CONFIG_OF), default="ddpg")
    args = parser.parse_args()
    torch.set_num_threads(1)  # the same for both: tiny networks, a shared machine

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            for name in ("ours", "sb3"):
                if args.only and name != args.only:
                    continue
                config = load_training_config(CONFIG_OF[args.algorithm],
                                              {"train.total_steps": args.steps})
                if name == "ours":
                    act, wall = run_ours(config, seed, Path(tmp))
                else:
                    act, wall = run_sb3(config, seed)
                eval_env = gym.make(config.env_id)
                episodes = [(config.train.eval_seed + i, None) for i in range(10)]
                result = evaluate(act, eval_env, episodes)
                rows.append((name, seed, result.mean_return, result.std_return, wall,
                             args.steps / wall))
                print(f"  {name} seed {seed}: {result.mean_return:.1f} +- "
                      f"{result.std_return:.1f} in {wall:.0f} s", flush=True)

    print(f"\n{args.algorithm.upper()} on Pendulum-v1, {args.steps} steps, deterministic "
          "evaluation on 10 episodes "
          f"(torch {torch.__version__}, 1 thread)")
    print(f"{'implementation':<16}{'seed':>5}{'mean return':>13}{'std':>8}{'wall s':>9}"
          f"{'steps/s':>9}")
    for name, seed, mean, std, wall, rate in rows:
        label = "ours" if name == "ours" else "stable-baselines3"
        print(f"{label:<16}{seed:>5}{mean:>13.1f}{std:>8.1f}{wall:>9.1f}{rate:>9.1f}")
    for name in ("ours", "sb3"):
        means = [r[2] for r in rows if r[0] == name]
        if len(means) > 1:
            print(f"{name}: mean over seeds {np.mean(means):.1f} (min {min(means):.1f})")
    print(f"rl-baselines3-zoo benchmark.md, {args.algorithm} Pendulum-v1 at 20k steps: "
          f"{ZOO[args.algorithm]}")


if __name__ == "__main__":
    main()
