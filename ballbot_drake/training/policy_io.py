"""A training run's policy files: STEM.pt (the actor, in the saved-policy
format of ``ballbot_drake/policy_file.py``) and STEM.json (how it came
about: the configuration, seed, steps, evaluation, commit), written by
``PolicyWriter`` as policy.pt, best_policy.pt and actors/step_NNNNNN.pt.
"""

import json
import subprocess
from pathlib import Path

import gymnasium as gym

from ballbot_drake.allocator import loaded as loaded_allocator
from ballbot_drake.policy_file import atomic_write_bytes, save_policy
from ballbot_drake.training.ballbot import policy_residual_base, policy_wedge_deg
from ballbot_drake.training.checkpoints import RunState
from ballbot_drake.training.config import TrainingConfig, config_to_dict


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and commit else None


class PolicyWriter:
    """STEM.pt (the actor) and STEM.json (how it came about) in the run folder."""

    def __init__(self, run_dir: Path, config: TrainingConfig, env: gym.Env):
        self.run_dir, self.config, self.env = run_dir, config, env
        self.git_commit = git_commit()
        # The malloc the training env's simulation actually ran with (its process's).
        self.env_allocator = getattr(env, "allocator", None) or loaded_allocator()
        # The canonical wedge the policy learns in (the Ballbot envs' option).
        self.residual_wedge_deg = policy_wedge_deg(config)
        self.residual_base = policy_residual_base(config)  # what the residual is added to

    def write(self, stem: str, algorithm, state: RunState, **extra) -> Path:
        """The actor of ``algorithm`` (an OffPolicyAlgorithm) as STEM; STEM may
        name a subfolder of the run folder (made where missing)."""
        config = self.config
        (self.run_dir / stem).parent.mkdir(parents=True, exist_ok=True)
        meta = {"env_id": config.env_id, "config": config_to_dict(config),
                "seed": config.train.seed, "steps": state.step,
                "episodes": state.episodes_done, "wall_time": round(state.wall_time(), 3),
                "env_allocator": self.env_allocator, **extra, "git_commit": self.git_commit}
        path = save_policy(self.run_dir / f"{stem}.pt", algorithm.actor, self.env, meta,
                           residual_wedge_deg=self.residual_wedge_deg,
                           residual_base=self.residual_base)
        atomic_write_bytes(self.run_dir / f"{stem}.json",
                           (json.dumps(meta, indent=2, allow_nan=True) + "\n").encode())
        return path


def start_from_policy(algorithm, path, config: TrainingConfig) -> None:
    """``train.init_policy``: a fresh run's actor and its target from the policy
    file at ``path``; TrainingError (one line) where the file or its network,
    frame or residual base does not fit the run."""
    from ballbot_drake.networks import Actor
    from ballbot_drake.policy_file import PolicyFileError, load_policy
    from ballbot_drake.training.errors import TrainingError

    try:
        policy = load_policy(path)
    except PolicyFileError as err:
        raise TrainingError(f"train.init_policy: {err}") from None
    actor = getattr(algorithm, "actor", None)
    target = getattr(algorithm, "actor_target", None)
    if not isinstance(actor, Actor) or target is None:
        raise TrainingError(f"train.init_policy needs an algorithm with a deterministic actor "
                            f"and its target (ddpg, td3), not {config.algorithm}")
    have = (policy.obs_dim, policy.act_dim, tuple(policy.actor.hidden_sizes),
            policy.actor.layer_norm, policy.actor.obs_clip)
    want = (actor.obs_dim, actor.act_dim, tuple(actor.hidden_sizes), actor.layer_norm,
            actor.obs_clip)
    if have != want:
        raise TrainingError(f"train.init_policy: {path} holds an actor (obs, act, hidden, "
                            f"layer norm, obs clip) {have}; this run's is {want}")
    for name, mine in (("residual_base", policy_residual_base(config)),
                       ("residual_wedge_deg", policy_wedge_deg(config))):
        if config.env_id.startswith("Ballbot") and getattr(policy, name) != mine:
            raise TrainingError(f"train.init_policy: {path} has {name} "
                                f"{getattr(policy, name)!r}, this run's env {mine!r}")
    actor.load_state_dict(policy.actor.state_dict())
    target.load_state_dict(policy.actor.state_dict())
    algorithm.actor_version += 1
