"""Hyperparameters of the learning algorithm and of a training run, typed,
loaded from YAML.

A training YAML file has these parts::

    env_id: BallbotRecovery-v0   # the default environment (``--env`` overrides)
    algorithm: ddpg              # optional (default ddpg): training/algorithms.py
    ddpg:   {...}                # DDPGConfig: DDPG's hyper-parameters
    td3:    {...}                # TD3Config: TD3's (algorithm: td3)
    sac:    {...}                # SACConfig: SAC's (algorithm: sac)
    train:  {...}                # TrainConfig: steps, evaluation, checkpoints, seed

and, for the Ballbot envs, ``env_config``, ``domain_randomization``, ``task``
(TaskConfig: what an episode scores, the paper's reward or the map's verdict)
and ``curriculum`` (CurriculumConfig: initial tilts at the policy's edge)
(training/ballbot.py, training/curriculum.py).

``load_training_config(path, overrides)`` returns the defaults overridden by
the file and then by ``overrides`` (a ``{"ddpg.tau": 0.01}`` mapping, as the
CLI's ``--set`` builds it).  Unknown fields, wrong types and impossible values
raise ``ConfigError`` naming the field.

The defaults are the paper's / stable-baselines' values (see
``training/configs/paper.yaml`` for the source of each).
"""


import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_load, yaml_load_typed

from ballbot_drake.allocator import ALLOCATORS
from ballbot_drake.training.algorithms import ALGORITHMS
from ballbot_drake.training.ballbot import DR_FACTORS, DomainRandomization, is_ballbot
from ballbot_drake.typed_yaml import (
    ConfigError,
    check_tree,
    convert,
    short_error,
    type_name,
    type_ok,
)

NOISE_TYPES = ("gaussian", "ou", "none")
WARMUP_MODES = ("zero", "uniform", "actor")


@dataclass
class DDPGConfig:
    """The agent: networks, optimisers, targets, exploration."""

    hidden_sizes: list[int] = field(default_factory=lambda: [64, 64])
    layer_norm: bool = True  # LayerNorm before each hidden ReLU (LnMlpPolicy)
    # The critic concatenates the action to the input of this hidden layer:
    # 1 = after the first hidden layer (DDPG paper, stable-baselines),
    # 0 = with the observation at the input (Stable-Baselines3, TD3).
    critic_action_layer: int = 1
    # Output layers start in U(-a, a); null keeps PyTorch's default init.
    final_layer_init: float | None = 3e-3
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    # L2 penalty 0.5 * critic_l2 * sum(W^2) on the critic's hidden-layer
    # weight matrices (no biases, no LayerNorm, no output layer).
    critic_l2: float = 1e-5
    batch_size: int = 128
    buffer_size: int = 50_000
    gamma: float = 0.99
    tau: float = 0.001
    # Observations clipped to [-obs_clip, obs_clip] at the networks' input;
    # null disables the clip.
    obs_clip: float | None = 5.0
    # Updates per environment step; fractional values accumulate
    # (0.5 = one update every second step).
    gradient_steps_per_env_step: float = 0.5
    # Exploration noise on the normalised [-1, 1] action.
    noise_type: str = "gaussian"  # "gaussian", "ou" or "none"
    noise_sigma: float = 0.2
    noise_theta: float = 0.15  # OU only
    noise_dt: float = 0.01  # OU only
    # The noise's sigma piecewise constant in the run's env steps: a list of
    # [step, sigma] pairs, steps increasing; from each step on, its sigma
    # (before the first, noise_sigma).  Empty: noise_sigma throughout.  The
    # authors' code annealed OU's 0.3 so (training/configs/paper_authors.yaml).
    noise_schedule: list[list[float]] = field(default_factory=list)
    # The first warmup_steps actions: "zero" (env action 0, plus noise),
    # "uniform" (uniform in the Box, plus noise, as SB3) or "actor" (plus noise).
    warmup: str = "zero"
    warmup_steps: int = 0
    learning_starts: int = 1000  # no update before this many env steps
    critic_burn_in_steps: int = 0  # the first updates train the critic only
    # Move each minibatch transition by a random symmetry of the environment
    # (the env's ``augment_batch``; BallbotRecovery-v0: its three wheels'
    # rotations and mirrors).  Not in the paper: an extension.
    symmetry_augmentation: bool = False
    # torch's fused Adam: the same algorithm, a single kernel (faster
    # steps on these small networks, docs/training.md "Speed options");
    # rounding differs in the last bits, so runs are not bit-for-bit those
    # of the default Adam.
    fused_adam: bool = False
    # The update's gradients by a written-out backward pass instead of
    # autograd (training/explicit_backward.py): the same update, the same
    # numbers bit for bit (the same kernels in the same order), about 2x
    # cheaper on these small networks.
    explicit_backward: bool = False
    # Act, and learn, as the compound controller in the diagram applies the
    # actor: in a canonical wedge, blended across its edges
    # (controller.residual_wedge_blend_deg of the env's config;
    # wedge_actor.WedgeBlendedActor); in the robot's frame or with the blend at 0,
    # the plain actor.  The gym env itself does not blend (it cannot: the
    # blend evaluates the actor twice); off, a policy learns without the
    # blend it is deployed with.  Not in the paper: an extension.
    wedge_blend: bool = False


@dataclass
class TD3Config:
    """TD3 (training/td3.py): DDPG's fields as they apply, TD3's three more.
    Defaults: Stable-Baselines3's TD3 (and the paper's exploration noise)."""

    hidden_sizes: list[int] = field(default_factory=lambda: [400, 300])  # SB3, the paper
    layer_norm: bool = False
    critic_action_layer: int = 0  # the action at the critics' input (SB3)
    final_layer_init: float | None = None  # PyTorch's default init (SB3)
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    batch_size: int = 256
    buffer_size: int = 1_000_000
    gamma: float = 0.99
    tau: float = 0.005
    obs_clip: float | None = None
    gradient_steps_per_env_step: float = 1.0
    noise_type: str = "gaussian"  # exploration, on the normalised action
    noise_sigma: float = 0.1  # the paper's N(0, 0.1)
    noise_theta: float = 0.15
    noise_dt: float = 0.01
    noise_schedule: list[list[float]] = field(default_factory=list)  # as ddpg's
    warmup: str = "uniform"  # SB3: uniform actions before learning_starts
    warmup_steps: int = 100
    learning_starts: int = 100
    # The actor and the targets are updated every policy_delay-th update.
    policy_delay: int = 2
    # Target policy smoothing: N(0, target_policy_noise^2) on the target
    # action, clipped to [-target_noise_clip, target_noise_clip]; 0: none.
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5
    symmetry_augmentation: bool = False  # as ddpg's
    wedge_blend: bool = False  # as ddpg's


@dataclass
class SACConfig:
    """SAC (training/sac.py).  Defaults: Stable-Baselines3's SAC.  It explores
    by its own Gaussian (no noise fields); its warm-up is its own policy."""

    hidden_sizes: list[int] = field(default_factory=lambda: [256, 256])
    layer_norm: bool = False
    critic_action_layer: int = 0
    final_layer_init: float | None = None
    actor_lr: float = 3e-4  # also the temperature's rate (SB3: one rate)
    critic_lr: float = 3e-4
    batch_size: int = 256
    buffer_size: int = 1_000_000
    gamma: float = 0.99
    tau: float = 0.005
    obs_clip: float | None = None
    gradient_steps_per_env_step: float = 1.0
    learning_starts: int = 100
    # The temperature alpha: learned from ent_coef toward target_entropy
    # (null: -act_dim), or fixed at ent_coef (learn_ent_coef false).
    ent_coef: float = 1.0
    learn_ent_coef: bool = True
    target_entropy: float | None = None
    target_update_interval: int = 1  # updates between the critics' soft updates
    symmetry_augmentation: bool = False  # as ddpg's
    # (the loops read these: SAC has no separate warm-up; no wedge blend)
    warmup: str = "actor"
    warmup_steps: int = 0
    wedge_blend: bool = False


WORKER_BACKENDS = ("process", "ray")


@dataclass
class TrainConfig:
    """One training run: budget, evaluation, checkpoints, seed."""

    total_steps: int = 100_000
    eval_every: int = 5_000  # env steps between deterministic evaluations
    eval_episodes: int = 10  # unless the env provides eval_reset_options
    eval_seed: int = 10_000  # eval episode i is reset with eval_seed + i
    checkpoint_every: int = 10_000  # at the first episode end after each multiple
    # Also keep every evaluated actor, as actors/step_NNNNNN.pt (and .json):
    # candidates for selection on a validation grid besides best_policy.pt
    # and policy.pt (about 26 kB each for the paper's networks).
    keep_evaluated_actors: bool = False
    # A fresh run's actor (and its target) from this policy file instead of
    # the random initialisation: e.g. a clone of the library controller's
    # recoveries (``ballbot library clone``); the critic starts fresh.  The
    # file's network, frame and residual base must be the run's.  "" : none.
    init_policy: str = ""
    seed: int = 0
    torch_threads: int = 1  # torch.set_num_threads; 0 leaves torch's default
    # Step the training env in its own process, which also acts (with a NumPy
    # copy of the actor), overlapping the simulation with the updates (which
    # then sample without the newest transition; see training/remote_env.py).
    # Worth it when the env step is slow.
    async_env: bool = False
    # With async_env on Linux, with two or more CPUs allowed: the loop keeps to
    # the first of them and the env's process to the last, so the two never
    # share a CPU or migrate (benchmarks/train_speed.py measures it).  Ignored
    # otherwise.
    pin_cpus: bool = False
    # With async_env: the malloc of the env's process, "system", "tcmalloc" or
    # "jemalloc" (ballbot_drake/allocator.py: the simulation steps 20-30 %
    # faster with either, with the same results).  One not installed gives a
    # warning and the system's.
    env_allocator: str = "system"
    # Train on this many environment workers (training/workers.py), each
    # acting itself, collected in rounds into the one replay buffer; 0: the
    # loop's own env (async_env then says where it runs).  With pin_cpus the
    # worker processes keep to the allowed CPUs in turn.
    env_workers: int = 0
    # Where the workers run: "process" (child processes on this machine) or
    # "ray" (Ray actors: a local Ray, or the cluster at ray_address).
    backend: str = "process"
    ray_address: str = ""  # with backend ray: host:port, ray://host:port or auto


TASKS = ("paper", "map")  # as ballbot_drake.gym_env.TASKS (not imported: Drake)
CURRICULUM_SOURCES = ("evaluation",)


@dataclass
class TaskConfig:
    """What a Ballbot episode scores (gym_env.BallbotRecoveryEnv's ``task``).

    "paper": the paper's reward, c - |beta| per step (c = gym.reward_constant
    of the env_config), episodes from gym.reset_beta_*_deg.  "map": the
    recovery map's verdict (gym_env.MapReward): success_reward if the episode
    ends not fallen and upright (beta below episode.recovered_angle_deg at
    episode.duration, as a map cell's "recovered"), -fall_cost on a fall
    (which ends it), and a shaping that sums to -tilt_cost times the
    episode's mean |beta| (rad).  The three numbers are the map task's only."""

    name: str = "paper"
    success_reward: float = 1.0
    fall_cost: float = 1.0
    tilt_cost: float = 1.0


@dataclass
class CurriculumConfig:
    """Initial tilts drawn at the current policy's recovery edge, per direction
    (training/curriculum.py).  Off (the default), each episode starts from the
    env's own draw (gym.reset_beta_*_deg).

    On, the directions are binned by the evaluation set's alphas (the env's
    gym.eval_alphas_deg); each deterministic evaluation of the loop sets each
    bin's edge between the largest beta recovered (every smaller one of the
    bin recovered too) and the next evaluated beta; an episode's alpha is
    uniform in [0, 360), its beta uniform in [edge - half_width_deg,
    edge + half_width_deg] of its alpha's bin (the nearest evaluated alpha),
    clipped to beta_range_deg."""

    enabled: bool = False
    source: str = "evaluation"  # where the edge comes from (the loop's evaluations)
    half_width_deg: float = 2.0
    beta_range_deg: list[float] = field(default_factory=lambda: [1.0, 30.0])
    # A bin's edge before its first evaluation (a run evaluates at step 0, so
    # only a curriculum switched on at a --resume starts from it).
    initial_edge_deg: float = 11.0
    # This share of the episodes starts from the env's own draw instead
    # (gym.reset_beta_*_deg), to keep the easy tilts in the buffer.
    base_fraction: float = 0.0


@dataclass
class TrainingConfig:
    env_id: str = "BallbotRecovery-v0"
    # A YAML file of the project's parameters (ballbot_drake/params.py) for
    # the Ballbot envs, passed as gym.make(env_id, config=...); "" is the
    # defaults.
    env_config: str = ""
    # The learning algorithm, a name in training/algorithms.py; its
    # hyper-parameters are the section its class names ("ddpg" for ddpg,
    # "td3" for td3, "sac" for sac).
    algorithm: str = "ddpg"
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)
    td3: TD3Config = field(default_factory=TD3Config)
    sac: SACConfig = field(default_factory=SACConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    domain_randomization: DomainRandomization = field(default_factory=DomainRandomization)
    task: TaskConfig = field(default_factory=TaskConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)


# --------------------------------------------------------------------------
# Loading


def load_training_config(
    path: str | Path | None = None, overrides: dict | None = None
) -> TrainingConfig:
    """Defaults, overridden by the YAML file at ``path``, then by ``overrides``.

    ``overrides`` maps dotted field names ("ddpg.tau", "env_id") to values.
    Raises ConfigError naming the field for a missing file, an unknown field,
    a wrong type or an impossible value.
    """
    config = TrainingConfig()
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"config file not found: {path}")
        try:
            raw = yaml_load(filename=str(path))
        except Exception as err:  # a YAML syntax error
            raise ConfigError(f"{path}: not valid YAML: {short_error(err)}") from None
        if raw is not None:
            try:
                check_tree(raw, TrainingConfig)
            except ConfigError as err:
                raise ConfigError(f"{path}: {err}") from None
            try:
                config = yaml_load_typed(
                    schema=TrainingConfig, filename=str(path), defaults=TrainingConfig()
                )
            except (RuntimeError, TypeError, ValueError, KeyError) as err:
                raise ConfigError(f"{path}: {short_error(err)}") from None
    for name, value in (overrides or {}).items():
        set_field(config, name, value)
    return validate_training_config(config)


def set_field(config: TrainingConfig, name: str, value) -> None:
    """Sets the dotted field ``name`` (e.g. "ddpg.tau"), checking its type."""
    parts = name.split(".")
    obj = config
    for i, part in enumerate(parts):
        fields = {f.name for f in dataclasses.fields(obj)}
        if part not in fields:
            where = ".".join(parts[:i]) or "the top level"
            raise ConfigError(
                f"unknown config field '{name}' ('{part}' is not a field of {where}; "
                f"known: {', '.join(sorted(fields))})"
            )
        kind = typing.get_type_hints(type(obj))[part]
        if i < len(parts) - 1:
            if not dataclasses.is_dataclass(kind):
                raise ConfigError(f"unknown config field '{name}'")
            obj = getattr(obj, part)
            continue
        if dataclasses.is_dataclass(kind):
            raise ConfigError(f"config field '{name}' is a section; set one of its fields")
        if not type_ok(value, kind):
            raise ConfigError(
                f"config field '{name}' must be of type {type_name(kind)}, got {value!r}"
            )
        setattr(obj, part, convert(value, kind))


def config_to_dict(config: TrainingConfig) -> dict:
    """Plain nested dict (lists, numbers, strings, None): safe for torch.save."""
    return dataclasses.asdict(config)


def config_from_dict(data: dict) -> TrainingConfig:
    """Inverse of config_to_dict, with the same checks as load_training_config."""
    check_tree(data, TrainingConfig)
    return validate_training_config(_build(TrainingConfig, data))


def _build(schema, data: dict):
    hints = typing.get_type_hints(schema)
    kwargs = {}
    for key, value in data.items():
        kind = hints[key]
        kwargs[key] = _build(kind, value) if dataclasses.is_dataclass(kind) else convert(
            value, kind
        )
    return schema(**kwargs)


# --------------------------------------------------------------------------
# Validation


def _require(ok: bool, name: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"config field '{name}' {message}")


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(
        value
    )


def _check_agent(d, section: str, positive, nonnegative) -> None:
    """The fields an algorithm's section shares with DDPGConfig (those it has)."""
    _require(len(d.hidden_sizes) >= 1 and all(n >= 1 for n in d.hidden_sizes),
             f"{section}.hidden_sizes",
             f"must list at least one positive layer width, got {d.hidden_sizes}")
    _require(0 <= d.critic_action_layer < len(d.hidden_sizes), f"{section}.critic_action_layer",
             f"must lie in [0, {len(d.hidden_sizes) - 1}] (a hidden layer index), "
             f"got {d.critic_action_layer}")
    for name in ("actor_lr", "critic_lr", "tau", "gradient_steps_per_env_step", "noise_dt"):
        if hasattr(d, name):
            positive(d, section, name)
    for name in ("critic_l2", "noise_sigma", "noise_theta"):
        if hasattr(d, name):
            nonnegative(d, section, name)
    for name in ("final_layer_init", "obs_clip"):
        value = getattr(d, name)
        _require(value is None or (_number(value) and value > 0), f"{section}.{name}",
                 f"must be null or a positive finite number, got {value!r}")
    _require(d.batch_size >= 1, f"{section}.batch_size",
             f"must be at least 1, got {d.batch_size}")
    _require(d.batch_size <= d.buffer_size, f"{section}.batch_size",
             f"({d.batch_size}) must not exceed {section}.buffer_size ({d.buffer_size})")
    _require(_number(d.gamma) and 0 <= d.gamma <= 1, f"{section}.gamma",
             f"must lie in [0, 1], got {d.gamma}")
    _require(d.tau <= 1, f"{section}.tau", f"must lie in (0, 1], got {d.tau}")
    if hasattr(d, "noise_type"):
        _require(d.noise_type in NOISE_TYPES, f"{section}.noise_type",
                 f"must be one of {NOISE_TYPES}, got {d.noise_type!r}")
    if hasattr(d, "noise_schedule"):
        _check_noise_schedule(d.noise_schedule, f"{section}.noise_schedule")
    _require(d.warmup in WARMUP_MODES, f"{section}.warmup",
             f"must be one of {WARMUP_MODES}, got {d.warmup!r}")
    for name in ("warmup_steps", "learning_starts", "critic_burn_in_steps"):
        if hasattr(d, name):
            value = getattr(d, name)
            _require(value >= 0, f"{section}.{name}", f"must be non-negative, got {value}")


def _check_noise_schedule(schedule, name: str) -> None:
    _require(all(len(pair) == 2 and all(_number(v) for v in pair) for pair in schedule), name,
             f"must be a list of [step, sigma] pairs, got {schedule!r}")
    steps = [pair[0] for pair in schedule]
    _require(all(s >= 0 and float(s).is_integer() for s in steps), name,
             f"must have whole, non-negative steps, got {steps}")
    _require(all(a < b for a, b in zip(steps, steps[1:])), name,
             f"must have increasing steps, got {steps}")
    _require(all(pair[1] >= 0 for pair in schedule), name,
             f"must have non-negative sigmas, got {[pair[1] for pair in schedule]}")


def _check_task(config: TrainingConfig) -> None:
    task, cur = config.task, config.curriculum
    _require(task.name in TASKS, "task.name", f"must be one of {TASKS}, got {task.name!r}")
    for name in ("success_reward", "fall_cost", "tilt_cost"):
        value = getattr(task, name)
        _require(_number(value) and value >= 0, f"task.{name}",
                 f"must be a non-negative finite number, got {value!r}")
    _require(task.name == "paper" or is_ballbot(config.env_id), "task.name",
             f"({task.name!r}) is for the Ballbot environments, not '{config.env_id}'")
    _require(cur.source in CURRICULUM_SOURCES, "curriculum.source",
             f"must be one of {CURRICULUM_SOURCES}, got {cur.source!r}")
    _require(_number(cur.half_width_deg) and cur.half_width_deg >= 0,
             "curriculum.half_width_deg",
             f"must be a non-negative finite number, got {cur.half_width_deg!r}")
    lo_hi = cur.beta_range_deg
    _require(len(lo_hi) == 2 and all(_number(v) for v in lo_hi)
             and 0 <= lo_hi[0] <= lo_hi[1] <= 60, "curriculum.beta_range_deg",
             f"must be a range [low, high] within [0, 60] degrees, got {lo_hi!r}")
    _require(_number(cur.initial_edge_deg) and 0 <= cur.initial_edge_deg <= 60,
             "curriculum.initial_edge_deg", f"must lie in [0, 60], got {cur.initial_edge_deg!r}")
    _require(_number(cur.base_fraction) and 0 <= cur.base_fraction <= 1,
             "curriculum.base_fraction", f"must lie in [0, 1], got {cur.base_fraction!r}")
    _require(not cur.enabled or is_ballbot(config.env_id), "curriculum.enabled",
             f"draws initial tilts of the Ballbot environments, not of '{config.env_id}'")


def validate_training_config(config: TrainingConfig) -> TrainingConfig:
    """Raises ConfigError naming the first impossible field; returns config."""
    d, t = config.ddpg, config.train

    def positive(obj, section, name):
        value = getattr(obj, name)
        _require(_number(value) and value > 0, f"{section}.{name}",
                 f"must be a positive finite number, got {value!r}")

    def nonnegative(obj, section, name):
        value = getattr(obj, name)
        _require(_number(value) and value >= 0, f"{section}.{name}",
                 f"must be a non-negative finite number, got {value!r}")

    _require(isinstance(config.env_id, str) and config.env_id.strip() != "", "env_id",
             f"must be a non-empty environment id, got {config.env_id!r}")
    _require(config.env_config == "" or Path(config.env_config).is_file(), "env_config",
             f"must name an existing YAML file (or be empty), got {config.env_config!r}")
    _require(config.algorithm in ALGORITHMS, "algorithm",
             f"must be one of {tuple(ALGORITHMS)}, got {config.algorithm!r}")

    dr = config.domain_randomization
    _require(isinstance(dr.variants, int) and 0 <= dr.variants <= 64,
             "domain_randomization.variants", f"must lie in [0, 64], got {dr.variants!r}")
    for name in DR_FACTORS + ("tilt_noise_deg", "delay_steps"):
        lo_hi = getattr(dr, name)
        _require(len(lo_hi) == 2 and all(_number(v) for v in lo_hi) and lo_hi[0] <= lo_hi[1],
                 f"domain_randomization.{name}", f"must be a range [low, high], got {lo_hi!r}")
        low_ok = lo_hi[0] > 0 if name in DR_FACTORS else lo_hi[0] >= 0
        _require(low_ok, f"domain_randomization.{name}",
                 f"must be {'positive' if name in DR_FACTORS else 'non-negative'}, "
                 f"got {lo_hi!r}")
    _require(dr.variants == 0 or is_ballbot(config.env_id),
             "domain_randomization.variants", "randomises the Ballbot environments only")

    _check_task(config)
    for section in ("ddpg", "td3", "sac"):
        _check_agent(getattr(config, section), section, positive, nonnegative)
    td3, sac = config.td3, config.sac
    _require(isinstance(td3.policy_delay, int) and td3.policy_delay >= 1, "td3.policy_delay",
             f"must be at least 1, got {td3.policy_delay!r}")
    for name in ("target_policy_noise", "target_noise_clip"):
        nonnegative(td3, "td3", name)
    positive(sac, "sac", "ent_coef")
    _require(sac.target_entropy is None or _number(sac.target_entropy), "sac.target_entropy",
             f"must be null or a finite number, got {sac.target_entropy!r}")
    _require(isinstance(sac.target_update_interval, int) and sac.target_update_interval >= 1,
             "sac.target_update_interval",
             f"must be at least 1, got {sac.target_update_interval!r}")
    _require(sac.warmup_steps == 0 or sac.warmup == "actor", "sac.warmup_steps",
             f"must be 0 (or sac.warmup 'actor'), got {sac.warmup_steps}: SAC explores by "
             "its own policy from the start")
    _require(not sac.wedge_blend, "sac.wedge_blend", "is not supported for SAC")

    for name in ("total_steps", "eval_every", "eval_episodes", "checkpoint_every"):
        value = getattr(t, name)
        _require(value >= 1, f"train.{name}", f"must be at least 1, got {value}")
    for name in ("eval_seed", "seed", "torch_threads"):
        value = getattr(t, name)
        _require(value >= 0, f"train.{name}", f"must be non-negative, got {value}")
    _require(t.env_allocator in ALLOCATORS, "train.env_allocator",
             f"must be one of {tuple(ALLOCATORS)}, got {t.env_allocator!r}")
    _require(t.env_allocator == "system" or t.async_env or t.env_workers > 0,
             "train.env_allocator",
             f"({t.env_allocator!r}) is for the env's own process: it needs "
             "train.async_env: true or train.env_workers (or set train.env_allocator: system)")
    _require(isinstance(t.env_workers, int) and 0 <= t.env_workers <= 256, "train.env_workers",
             f"must lie in [0, 256], got {t.env_workers!r}")
    _require(t.backend in WORKER_BACKENDS, "train.backend",
             f"must be one of {WORKER_BACKENDS}, got {t.backend!r}")
    _require(t.backend == "process" or t.env_workers > 0, "train.backend",
             f"({t.backend!r}) is for the env workers: it needs train.env_workers >= 1")
    _require(not t.ray_address or t.backend == "ray", "train.ray_address",
             "needs train.backend: ray")
    _require(not (t.async_env and t.env_workers > 0), "train.async_env",
             "and train.env_workers exclude each other (the workers step asynchronously "
             "already): set one")
    _require(not d.wedge_blend or (not d.explicit_backward and not t.async_env
                                   and t.env_workers == 0), "ddpg.wedge_blend",
             "acts in the loop's own env only, with autograd: not with ddpg.explicit_backward, "
             "train.async_env or train.env_workers")
    _require(not d.wedge_blend or is_ballbot(config.env_id), "ddpg.wedge_blend",
             "is for the Ballbot environments (their canonical wedge)")
    _require(not td3.wedge_blend or (not t.async_env and t.env_workers == 0),
             "td3.wedge_blend", "acts in the loop's own env only: not with train.async_env "
             "or train.env_workers")
    _require(not td3.wedge_blend or is_ballbot(config.env_id), "td3.wedge_blend",
             "is for the Ballbot environments (their canonical wedge)")
    return config
