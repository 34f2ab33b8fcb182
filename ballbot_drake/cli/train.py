"""``ballbot train`` (DDPG training) and ``ballbot evaluate`` (a saved policy,
run deterministically).

The training itself is ``ballbot_drake.training.loop.train``; this module
reads the options (a training YAML, --set FIELD=VALUE overrides, --resume,
--algorithm) and prints the outcome.  The training package, the policy
file and the envs are imported when a command runs, not at the top (they
import torch and Drake: heavy for ``ballbot``'s other commands and --help).

Exit codes: 0 done, 2 a problem with the input (config, env id, checkpoint,
policy file), 130 interrupted by Ctrl-C (after saving a checkpoint).
"""

import argparse
import json
import sys
from pathlib import Path

from pydrake.common.yaml import yaml_load

from .. import paths
from ..params import ConfigError
from .common import workers_arg

# ``train`` without --config (and without --resume): the configuration for its
# environment, in training/configs/ (found as ballbot_drake/paths.py says);
# any other environment gets the TrainingConfig defaults.
DEFAULT_CONFIGS = {"Pendulum-v1": "pendulum.yaml", "BallbotRecovery-v0": "paper.yaml"}
DEFAULT_ENV = "BallbotRecovery-v0"  # TrainingConfig's env_id


def default_config(env_id: str) -> tuple[Path | None, str]:
    """The training YAML ``train`` reads for ``env_id`` when no --config is
    given (None: the TrainingConfig defaults), and a note saying which."""
    name = DEFAULT_CONFIGS.get(env_id)
    if name is None:
        return None, f"no --config: the built-in TrainingConfig defaults for '{env_id}'"
    path = paths.CONFIGS_DIR / name
    if not path.is_file():
        return None, (f"no --config: {path} not found (the package is not in a checkout of "
                      f"the project), so the built-in TrainingConfig defaults for "
                      f"'{env_id}'; give --config training/configs/{name} to use it")
    return path, f"no --config: {path} for '{env_id}'"


def add_train_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "train", help="train DDPG, TD3 or SAC on a gymnasium environment",
        description="Train DDPG, TD3 or SAC (--algorithm; see training/configs/*.yaml). "
                    "Writes checkpoint.pt, progress.csv, episodes.csv, learning_curve.png, "
                    "policy.pt and policy.json into --out.")
    defaults = ", ".join(f"training/configs/{name} for {env}"
                         for env, name in DEFAULT_CONFIGS.items())
    p.add_argument("--config", type=Path,
                   help=f"training YAML; default: {defaults}, the built-in TrainingConfig "
                        "defaults for any other --env (a note says which); with --resume, "
                        "the checkpoint's configuration")
    p.add_argument("--env", help="gymnasium environment id (overrides the config's env_id; "
                                 f"without --config, default {DEFAULT_ENV})")
    p.add_argument("--steps", type=int, help="total environment steps (train.total_steps)")
    p.add_argument("--out", type=Path, required=True, help="run folder, e.g. runs/NAME")
    p.add_argument("--seed", type=int, help="train.seed")
    p.add_argument("--algorithm", metavar="NAME",
                   help="the learning algorithm, a name in training/algorithms.py (the "
                        "config's algorithm; default ddpg)")
    p.add_argument("--resume", action="store_true",
                   help="continue OUT/checkpoint.pt up to --steps in total")
    p.add_argument("--force", action="store_true",
                   help="overwrite a run folder that already holds a checkpoint")
    p.add_argument("--eval-every", type=int, help="train.eval_every (env steps)")
    p.add_argument("--eval-episodes", type=int, help="train.eval_episodes")
    p.add_argument("--checkpoint-every", type=int, help="train.checkpoint_every (env steps)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any config field, e.g. --set ddpg.learning_starts=100 "
                        "(repeatable; VALUE is YAML)")
    p.add_argument("--workers", type=workers_arg, metavar="N",
                   help="train on N environment workers sharing one replay buffer "
                        "(train.env_workers; sets train.async_env false); see docs/training.md")
    p.add_argument("--backend", choices=("process", "ray"),
                   help="where the --workers run: child processes here (default) or Ray actors "
                        "(train.backend)")
    p.add_argument("--ray-address", metavar="ADDR",
                   help="with --backend ray: the cluster, host:port, ray://host:port or auto "
                        "(default: a local Ray) (train.ray_address)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_train)
    return p


def add_study_parser(subparsers) -> argparse.ArgumentParser:
    from .common import add_backend_options

    p = subparsers.add_parser(
        "study", help="train algorithms x seeds, each run a task (local pool or Ray)",
        description="Train every --algorithms x --seeds run from one training YAML, each in "
                    "OUT/ALGORITHM_sSEED, as tasks of the maps' runner (a local process pool "
                    "or Ray). The same command again resumes: finished runs are skipped, "
                    "unfinished ones continue from their checkpoints; a larger --steps "
                    "continues every run; new seeds or algorithms start only those runs. "
                    "Writes study.json, study.csv and study.png (the evaluations against "
                    "environment steps) into --out. Each run is one process; runs go in "
                    "parallel by --workers.")
    p.add_argument("--config", type=Path, required=True,
                   help="training YAML (e.g. training/configs/map_task.yaml)")
    p.add_argument("--algorithms", nargs="+", default=None, metavar="NAME",
                   help="algorithms, names in training/algorithms.py (default: all of them: "
                        "ddpg td3 sac)")
    p.add_argument("--seeds", nargs="+", type=int, default=[1], metavar="SEED",
                   help="seeds (default: 1)")
    p.add_argument("--steps", type=int, required=True,
                   help="environment steps each run is trained to (train.total_steps)")
    p.add_argument("--out", type=Path, required=True, help="the study's folder")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any config field in every run (repeatable; as for train)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    add_backend_options(p)
    p.set_defaults(func=run_study)
    return p


def run_study(args) -> int:
    from ..cells import CellsError
    from ..training.algorithms import ALGORITHMS
    from ..training.errors import TrainingError
    from ..training.study import make_spec
    from ..training.study import run_study as study

    try:
        # --workers here is runs at once (not train.env_workers): only --set overrides.
        spec = make_spec(args.config, _set_overrides(args.set),
                         args.algorithms or list(ALGORITHMS),
                         args.seeds,
                         args.steps)
        rows = study(spec, args.out, workers=args.workers, backend=args.backend,
                     ray_address=args.ray_address, progress=not args.no_progress)
    except (ConfigError, TrainingError, CellsError) as err:
        return _error("study", err)
    except KeyboardInterrupt:
        return 130
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"{'run':<12} {'steps':>9} {'wall s':>8} {'final':>22} {'best (step)':>22}")
    for r in rows:
        def show(rec, ret):
            return f"recovered {rec:.0%}" if rec is not None else f"return {ret:.1f}"
        best = show(r["best_recovered_fraction"], r["best_mean_return"]) \
            if r["best_step"] is not None else "-"
        print(f"{r['run']:<12} {r['trained_steps']:>9} {r['wall_s']:>8.0f} "
              f"{show(r['final_recovered_fraction'], r['final_mean_return']):>22} "
              f"{best + ' (' + str(r['best_step']) + ')':>22}")
    print(f"wrote {args.out}/study.json, study.csv, study.png")
    return 0


def add_evaluate_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "evaluate", help="run a saved policy deterministically",
        description="Run EPISODES deterministic episodes of a saved policy (reset seeds "
                    "SEED..SEED+EPISODES-1) in the environment it was trained in, and print "
                    "the mean and std of the return (and, for the Ballbot envs, the share "
                    "recovered).")
    p.add_argument("--env", help="gymnasium environment id (default: the policy's env_id)")
    p.add_argument("--env-config", type=Path, metavar="FILE",
                   help="parameter YAML for the Ballbot envs (default: the env_config the "
                        "policy was trained with, from its file)")
    p.add_argument("--policy", type=Path, required=True, help="policy.pt file")
    p.add_argument("--episodes", type=int, default=10, help="number of episodes (default: 10)")
    p.add_argument("--seed", type=int, default=0,
                   help="reset seed of the first episode (default: 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_evaluate)
    return p


def _error(command: str, message) -> int:
    print(f"ballbot {command}: error: {message}", file=sys.stderr)
    return 2


def _set_overrides(items) -> dict:
    """--set FIELD=VALUE items as {field: value} (VALUE read as YAML)."""
    overrides = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--set expects FIELD=VALUE, got {item!r}")
        try:
            value = yaml_load(data=f"value: {text}")["value"]
        except Exception:
            raise ConfigError(f"--set {name}: cannot read {text!r} as a YAML value") from None
        overrides[name.strip()] = value
    return overrides


def _overrides(args) -> dict:
    """train's overrides: --set, then the options that name a config field."""
    overrides = _set_overrides(args.set)
    for flag, name in (("env", "env_id"), ("algorithm", "algorithm"),
                       ("steps", "train.total_steps"),
                       ("seed", "train.seed"), ("eval_every", "train.eval_every"),
                       ("eval_episodes", "train.eval_episodes"),
                       ("checkpoint_every", "train.checkpoint_every"),
                       ("workers", "train.env_workers"), ("backend", "train.backend"),
                       ("ray_address", "train.ray_address")):
        if getattr(args, flag, None) is not None:
            overrides[name] = getattr(args, flag)
    if getattr(args, "workers", None) is not None:  # the workers step asynchronously already
        overrides["train.async_env"] = False
    return overrides


def run_train(args) -> int:
    from ..training.checkpoints import checkpoint_config
    from ..training.config import (
        load_training_config,
        set_field,
        validate_training_config,
    )
    from ..training.errors import TrainingError
    from ..training.loop import train

    try:
        overrides = _overrides(args)
        if args.config is None and not args.resume:
            path, note = default_config(args.env or DEFAULT_ENV)
            print(f"ballbot train: note: {note}", file=sys.stderr)
            config = load_training_config(path, overrides)
        elif args.config is None:
            config = checkpoint_config(args.out)
            for name, value in overrides.items():
                set_field(config, name, value)
            validate_training_config(config)
        else:
            config = load_training_config(args.config, overrides)
        result = train(config, args.out, resume=args.resume, force=args.force,
                       progress=not args.no_progress)
    except (ConfigError, TrainingError) as err:
        return _error("train", err)
    except KeyboardInterrupt:
        return 130
    summary = result.final_eval.summary() if result.final_eval else "no evaluation"
    print(f"trained {result.steps} steps ({result.episodes} episodes) in "
          f"{result.wall_time:.0f} s; final evaluation: {summary}; policy: {result.policy_path}")
    return 0


def _evaluation_env_config(args, policy, env_id: str) -> str:
    """The parameter file for evaluating ``policy`` ("" = the defaults):
    --env-config, or the one its training run used (a relative path is
    looked up from here, then from the project's root)."""
    from ..training.ballbot import is_ballbot
    from ..training.errors import TrainingError

    if args.env_config is not None:
        if not is_ballbot(env_id):
            raise TrainingError(f"--env-config is for the Ballbot environments, not '{env_id}'")
        if not args.env_config.is_file():
            raise TrainingError(f"--env-config: no such file: {args.env_config}")
        return str(args.env_config)
    trained = (policy.metadata.get("config") or {}).get("env_config") or ""
    if not trained or not is_ballbot(env_id):
        return ""
    for candidate in (Path(trained), paths.REPO_ROOT / trained):
        if candidate.is_file():
            return str(candidate)
    raise TrainingError(f"the policy was trained with env_config {trained}, which is not "
                        "found here; give --env-config FILE")


def _check_policy_frame(env, policy) -> None:
    """A Ballbot policy acts in the frame it was trained in (its file says)."""
    from ..policy import canonical_frame
    from ..policy_file import PolicyFileError
    from ..training.envs import env_attr

    config = env_attr(env, "config")
    if config is None or not hasattr(config, "controller"):
        return
    env_frame = config.controller.residual_wedge_deg
    if policy.residual_wedge_deg != env_frame:
        def name(centre):
            return "the robot's frame" if centre is None else f"the wedge at {centre:g} deg"
        raise PolicyFileError(
            f"the policy acts in {name(policy.residual_wedge_deg)}, the environment in "
            f"{name(env_frame)} (controller.residual_wedge_deg); give --env-config")
    canonical_frame(config, policy.residual_wedge_deg)  # a wedge this robot has
    if policy.residual_base != config.controller.residual_base:
        raise PolicyFileError(
            f"the policy was trained on top of the {policy.residual_base} controller, the "
            f"environment's controller.residual_base is {config.controller.residual_base!r}; "
            "give --env-config")


def run_evaluate(args) -> int:
    from ..policy_file import PolicyFileError, load_policy
    from ..training.envs import make_env
    from ..training.errors import TrainingError
    from ..training.evaluation import evaluate

    if args.episodes < 1:
        return _error("evaluate", f"--episodes must be at least 1, got {args.episodes}")
    try:
        policy = load_policy(args.policy)
        env_id = args.env or policy.env_id
        if not env_id:
            raise TrainingError("the policy names no environment; give --env")
        env_config = _evaluation_env_config(args, policy, env_id)
        env = make_env(env_id, env_config)
        _check_policy_frame(env, policy)
        policy.check_observation_size(env.observation_space.shape[0])
        if env.action_space.shape[0] != policy.act_dim:
            raise PolicyFileError(f"policy gives actions of size {policy.act_dim}, "
                                  f"environment '{env_id}' takes {env.action_space.shape[0]}")
    except (PolicyFileError, TrainingError) as err:
        return _error("evaluate", err)
    try:
        episodes = [(args.seed + i, None) for i in range(args.episodes)]
        result = evaluate(policy.act, env, episodes)
    finally:
        env.close()
    if args.json:
        print(json.dumps({
            "env": env_id, "env_config": env_config or None, "policy": str(args.policy),
            "episodes": args.episodes,
            "seed": args.seed, "mean_return": result.mean_return,
            "std_return": result.std_return, "recovered_fraction": result.recovered_fraction,
            "nonfinite_episodes": result.nonfinite_episodes, "returns": result.returns,
        }))
    else:
        last = args.seed + args.episodes - 1
        text = (f"{env_id}, {args.policy}: {args.episodes} episodes (seeds {args.seed}..{last}):"
                f" mean return {result.mean_return:.2f}, std {result.std_return:.2f}")
        if result.recovered_fraction is not None:
            text += f", recovered {result.recovered_fraction:.0%}"
        if result.nonfinite_episodes:
            text += (f"; {result.nonfinite_episodes} episode(s) ended by a non-finite action "
                     "(counted as failed)")
        print(text)
    return 0
