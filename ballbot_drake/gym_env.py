"""The recovery task as a gymnasium environment, on ``pydrake.gym.DrakeGymEnv``.

``BallbotRecovery-v0`` (registered on import):

- the simulator runs the compound closed loop of ``build_diagram`` with the
  residual as the action port, plus a reward system;
- action: the residual virtual-wheel target speed in the sagittal and
  coronal plane, normalised to [-1, 1] and scaled by gym.action_amplitude
  (``policy.residual_scale``: about the largest motor speed of the task),
  held for one step of ``controller.residual_period`` (20 ms);
- observation: the estimator's [tilt_x, tilt_y, tilt rates, z, ball
  velocity] divided by ``policy.OBSERVATION_SCALE`` (order one).  The paper's
  state is tilt and tilt rate in both planes and z; we add the ball's
  velocity, the one part of the LQR's state missing from the paper's
  observation, so the residual can tell a ball already rolling under the
  body from one at rest (docs/gym.md); with ``controller.residual_wedge_deg``
  set, observation and action are in that canonical wedge
  (``symmetry``);
- reward (``task``): "paper" (the default): -|beta| + c, beta in rad,
  c = 0.7 (the paper's); "map": what a recovery map scores (``MapReward``):
  +success_reward on the last step of an episode that ends not fallen and
  upright (``info["recovered"]``, the map's verdict), -fall_cost on the step
  that falls, and a small per-step shaping -tilt_cost |beta| dt / duration
  (over a whole episode, -tilt_cost times its mean tilt in rad);
- terminated on a fall (beta past the fall angle, or the ball out of the
  wheels, or a non-finite action); truncated at the episode's duration, or
  when Drake's solver fails (``info["solver_error"]``);
- reset draws alpha uniform in [0, 360) and beta uniform in
  [gym.reset_beta_min_deg, gym.reset_beta_max_deg] from the env's seeded
  RNG, or takes ``options={"alpha_deg": a, "beta_deg": b}``;
- ``info`` carries the outcome: alpha_deg, beta_deg, tilt_deg, fell,
  fall_reason, recovered (not fallen and near upright now; read it at the
  episode's end), solver_error.  (DrakeGymEnv never calls its own
  ``info_handler``: its check is always false, so we fill ``info`` here.)

``eval_reset_options`` lists the fixed evaluation tilts (gym.eval_alphas_deg
times gym.eval_betas_deg) that the training loop evaluates on.
"""

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from pydrake.gym import DrakeGymEnv
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from .diagram import add_controlled_ballbot, export_ports
from .estimator import OBSERVATION_NAMES, StateIndex
from .params import Config, load_config
from .policy import OBSERVATION_SCALE, canonical_frame, normalize_observation, residual_scale
from .recovery import MAX_BETA_DEG, add_episode_monitor, apply_initial_tilt, cos_tilt, settled_state
from .symmetry import move_observation, symmetry_matrices

ENV_ID = "BallbotRecovery-v0"
TASKS = ("paper", "map")  # what an episode scores: the paper's reward, or the map's verdict


@dataclass(frozen=True)
class MapReward:
    """The "map" task's reward: the recovery map's verdict on the episode.

    The map (``maps.run_cell``, ``recovery.EpisodeRunner``) counts a tilt
    recovered when the episode of ``episode.duration`` ends not fallen and
    with beta below ``episode.recovered_angle_deg``.  So an episode's return
    is ``success_reward`` (recovered), ``-fall_cost`` (fell: the episode ends
    there) or 0 (neither: still tilted at the end, or the solver failed),
    plus a shaping that sums to -tilt_cost times the episode's mean |beta|
    (rad) over a whole episode: small against the verdict for tilt_cost of
    order one or less (beta is below 0.61 rad, the fall angle).
    """

    success_reward: float = 1.0
    fall_cost: float = 1.0
    tilt_cost: float = 1.0

    def __post_init__(self):
        for name in ("success_reward", "fall_cost", "tilt_cost"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"MapReward.{name} must be a non-negative finite number, "
                                 f"got {value!r}")


class RecoveryReward(LeafSystem):
    """Input "tilt" [tilt_x, tilt_y, beta]; output "reward" = c - beta."""

    def __init__(self, constant: float):
        super().__init__()
        self._c = constant
        self._tilt = self.DeclareVectorInputPort("tilt", 3)
        self.DeclareVectorOutputPort("reward", BasicVector(1), self._calc)

    def _calc(self, context, output):
        output.SetAtIndex(0, self._c - abs(self._tilt.Eval(context)[2]))


def build_env_diagram(config: Config, reward_constant: float | None = None):
    """The compound closed loop with the residual input and a reward port
    (c - |beta|, c = ``reward_constant``, default the config's)."""
    if reward_constant is None:
        reward_constant = config.gym.reward_constant
    builder = DiagramBuilder()
    handles = add_controlled_ballbot(builder, config, "compound")
    export_ports(builder, handles)
    reward = builder.AddNamedSystem("reward", RecoveryReward(reward_constant))
    builder.Connect(handles.estimator.GetOutputPort("tilt"), reward.get_input_port(0))
    builder.ExportOutput(reward.get_output_port(0), "reward")
    add_episode_monitor(builder, handles, config)  # a fall ends the episode
    diagram = builder.Build()
    diagram.set_name("ballbot_gym_env")
    return diagram, handles


class BallbotRecoveryEnv(DrakeGymEnv):
    """Recovery from an initial tilt, with the LQR in the loop (see module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, config: Config | str | None = None, render_mode=None,
                 task: str = "paper", success_reward: float = 1.0, fall_cost: float = 1.0,
                 tilt_cost: float = 1.0):
        """``task``: "paper" (the paper's reward) or "map" (the map's verdict,
        ``MapReward`` with ``success_reward``, ``fall_cost`` and ``tilt_cost``,
        which the paper's task ignores)."""
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}: one of {TASKS}")
        if config is None or isinstance(config, str):
            config = load_config(config)
        self.config = config
        self.task = task
        self._map_reward = (MapReward(success_reward, fall_cost, tilt_cost) if task == "map"
                            else None)
        # The map task's shaping reads the reward port as -|beta| (c = 0).
        diagram, handles = build_env_diagram(config, 0.0 if task == "map" else None)
        self._handles = handles
        self._plant = handles.model.plant
        self._index = StateIndex(self._plant, handles.model.ball, handles.model.body)
        self._monitor = diagram.GetSubsystemByName("episode_monitor")
        self._settled = settled_state(config)
        self._scale = residual_scale(config)
        # The agent's frame (None: the robot's).
        self._frame = canonical_frame(config, config.controller.residual_wedge_deg)
        # For the agent (ddpg.wedge_blend): the frame, whose blend the diagram applies.
        self.canonical_frame = self._frame
        self._G = np.eye(2)  # the current observation's move into it
        self._duration = config.episode.duration
        self._step_period = config.controller.residual_period
        self._recovered_rad = math.radians(config.episode.recovered_angle_deg)
        self._fall = None
        simulator = Simulator(diagram)
        # The simulator keeps this context for the env's life (reset reuses it).
        self._plant_context = self._plant.GetMyContextFromRoot(simulator.get_context())
        n_obs = len(OBSERVATION_NAMES)
        super().__init__(
            simulator=simulator,
            time_step=self._step_period,
            action_space=gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
            observation_space=gym.spaces.Box(-np.inf, np.inf, shape=(n_obs,),
                                             dtype=np.float64),
            reward="reward",
            action_port_id="residual",
            observation_port_id="observation",
            render_mode="human",
        )
        self.metadata = {"render_modes": []}
        self.render_mode = render_mode
        g = config.gym
        self.eval_reset_options = [
            {"alpha_deg": float(a), "beta_deg": float(b)}
            for b in g.eval_betas_deg for a in g.eval_alphas_deg
        ]
        self._alpha = self._beta = 0.0
        self._step_index = 0
        # For the training loop's symmetry augmentation (ddpg.symmetry_augmentation).
        self.augment_batch = BatchAugmenter(config.robot.wheel_azimuths_deg)

    # --- Drake side -----------------------------------------------------------
    def _plant_positions(self) -> np.ndarray:
        return self._plant.GetPositions(self._plant_context)

    # --- gym side ---------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = dict(options or {})
        unknown = set(options) - {"alpha_deg", "beta_deg"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}: this env takes "
                             "alpha_deg and beta_deg")
        gym.Env.reset(self, seed=seed)
        g = self.config.gym
        alpha = options.get("alpha_deg")
        beta = options.get("beta_deg")
        if alpha is None:
            alpha = float(self.np_random.uniform(0.0, 360.0))
        if beta is None:
            beta = float(self.np_random.uniform(g.reset_beta_min_deg, g.reset_beta_max_deg))
        if not (math.isfinite(alpha) and math.isfinite(beta) and 0 <= beta <= MAX_BETA_DEG):
            raise ValueError(f"reset needs a finite alpha and a beta in [0, {MAX_BETA_DEG:g}], got "
                             f"{alpha}, {beta}")
        self._alpha, self._beta = float(alpha), float(beta)
        self._fall = None
        self._monitor.reset()
        h = self._handles  # the controller's own per-episode state (the library's logs)
        h.controller.reset(h.controller_ports)
        simulator = self.simulator
        context = simulator.get_mutable_context()
        context.SetTime(0.0)
        simulator.get_system().SetDefaultContext(context)
        apply_initial_tilt(self._plant, self._plant.GetMyMutableContextFromRoot(context),
                           self._settled, self._alpha, self._beta)
        self.action_port.FixValue(context, np.zeros(2))
        self._step_index = 0
        simulator.Initialize()
        return self._observe(context), self._info(solver_error=False)

    def _observe(self, context) -> np.ndarray:
        """The agent's observation: normalised, and in the canonical frame
        when there is one (its move is kept to turn the next action back)."""
        observation = self.observation_port.Eval(context)
        if self._frame is not None:
            self._G, observation = self._frame.observation(observation)
        return normalize_observation(observation)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(2)
        simulator = self.simulator
        context = simulator.get_mutable_context()
        if not np.all(np.isfinite(action)):
            self._fall = "policy_nan"
            reward = 0.0 if self._map_reward is None else -self._map_reward.fall_cost
            return self._observe(context), reward, True, False, self._info(solver_error=False)
        action = np.clip(action, -1.0, 1.0)
        if self._frame is not None:
            action = self._frame.action(self._G, action)
        self.action_port.FixValue(context, self._scale * action)
        # Step to an exact multiple of the period, so the residual's hold
        # samples this action at the step's start (summing time steps in
        # floating point would sometimes land just past the sample).
        self._step_index += 1
        target = self._step_index * self._step_period
        solver_error = False
        try:
            status = simulator.AdvanceTo(target)
            terminated = status.reason() == status.ReturnReason.kReachedTerminationCondition
            if self._monitor.fall is not None:
                self._fall = self._monitor.fall[0]
        except RuntimeError:  # the contact solver failed: end, and say so
            solver_error, terminated = True, False
        obs = self._observe(context)
        reward = 0.0 if solver_error else float(self.reward(simulator.get_system(), context))
        truncated = solver_error or (not terminated and target >= self._duration - 1e-9)
        info = self._info(solver_error)
        if self._map_reward is not None:
            reward = self._map_step_reward(reward, bool(terminated), bool(truncated), info)
        return obs, reward, bool(terminated), bool(truncated), info

    def _map_step_reward(self, minus_beta: float, terminated: bool, truncated: bool,
                         info: dict) -> float:
        """The map task's reward of a step (``MapReward``); ``minus_beta``: the
        reward port's -|beta| (0 after a solver failure)."""
        m = self._map_reward
        reward = m.tilt_cost * minus_beta * self._step_period / self._duration
        if terminated:  # a fall (the verdict "fell")
            reward -= m.fall_cost
        elif truncated and info["recovered"]:  # the end, upright: "recovered"
            reward += m.success_reward
        return reward

    def planar_state(self) -> np.ndarray:
        """The estimator's planar state now (8: sagittal then coronal
        [theta, phi, theta', phi']), what the controllers act on."""
        return self.simulator.get_system().GetOutputPort("planar_state").Eval(
            self.simulator.get_context())

    def action_for_residual(self, residual) -> np.ndarray:
        """The action that gives ``residual`` (rad/s on the sagittal and
        coronal virtual-wheel targets, the robot's frame) at the next step:
        moved into the current observation's frame and divided by the action's
        amplitude, unclipped (``step`` clips to [-1, 1])."""
        return self._G @ np.asarray(residual, dtype=float) / self._scale

    def _info(self, solver_error: bool) -> dict:
        q = self._plant_positions()
        cos_beta = cos_tilt(q[self._index.body_q:self._index.body_q + 4])
        tilt = math.acos(max(-1.0, min(1.0, cos_beta))) if math.isfinite(cos_beta) else math.nan
        fell = self._fall is not None
        return {
            "alpha_deg": self._alpha,
            "beta_deg": self._beta,
            "tilt_deg": math.degrees(tilt),
            "fell": fell,
            "fall_reason": self._fall,
            "recovered": (not fell) and (not solver_error) and tilt < self._recovered_rad,
            "solver_error": solver_error,
        }

    def render(self):
        return None


# --- the robot's symmetry ------------------------------------------------------

def transform_observations(obs: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Normalised observations (N x 7) of the robot moved by G (exactly).

    The tilt (the estimator's tilt vector), its rate and the ball's velocity
    are horizontal vectors and move by G; the height is invariant.
    """
    return move_observation(obs * OBSERVATION_SCALE, G) / OBSERVATION_SCALE


class BatchAugmenter:
    """augment(obs, actions, next_obs, rng): each transition moved by a
    random element of the robot's symmetry group (reward and termination are
    invariant).  The residual's (sagittal, coronal) is a horizontal vector
    (the direction it rolls the ball), so it moves like the tilt.  A plain
    object, so that it pickles (the training loop may run the env in
    another process)."""

    def __init__(self, wheel_azimuths_deg):
        self.mats = symmetry_matrices(wheel_azimuths_deg)

    def __call__(self, obs, actions, next_obs, rng):
        which = rng.integers(0, len(self.mats), size=len(obs))
        obs, actions, next_obs = obs.copy(), actions.copy(), next_obs.copy()
        for k, G in enumerate(self.mats):
            rows = which == k
            if k == 0 or not rows.any():
                continue
            obs[rows] = transform_observations(obs[rows].astype(np.float64), G)
            next_obs[rows] = transform_observations(next_obs[rows].astype(np.float64), G)
            actions[rows] = np.clip(actions[rows] @ G.T, -1.0, 1.0)
        return obs, actions, next_obs


def register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="ballbot_drake.gym_env:BallbotRecoveryEnv")


register()
