"""Train Stable-Baselines3's TD3 on BallbotRecovery-v0 (needs `pip install '.[sb3]'`).

    python examples/train_sb3_td3.py --steps 50000 --out runs/td3

The environment is a plain gymnasium env, so any SB3 algorithm with a Box
action space trains on it unchanged.  The action is a residual on top of the
LQR, so the zero action is already a working controller; TD3's default
exploration (uniform random actions for ``learning_starts`` steps) is
replaced here by small Gaussian noise around zero, as residual RL advises.
"""

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import ballbot_drake.gym_env  # noqa: F401  (registers BallbotRecovery-v0)


def main(argv=None):
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--out", type=Path, default=Path("runs/td3"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", type=Path,
                        help="the robot's YAML (episodes, evaluation tilts ...; default: "
                             "the defaults of ballbot_drake/params.py)")
    args = parser.parse_args(argv)

    env = gym.make("BallbotRecovery-v0",
                   config=None if args.config is None else str(args.config))
    model = TD3("MlpPolicy", env, seed=args.seed, learning_starts=min(1000, args.steps // 2),
                action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
                policy_kwargs={"net_arch": [64, 64]}, verbose=0)
    model.learn(total_timesteps=args.steps)
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "td3_ballbot")

    # Evaluate on the environment's fixed evaluation tilts.
    options = env.unwrapped.eval_reset_options
    recovered = 0
    for i, opt in enumerate(options):
        obs, _ = env.reset(seed=i, options=opt)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        recovered += bool(info["recovered"])
    print(f"TD3 after {args.steps} steps: recovered {recovered}/{len(options)} evaluation "
          f"tilts; saved {args.out / 'td3_ballbot.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
