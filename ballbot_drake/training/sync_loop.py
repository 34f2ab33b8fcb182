"""The synchronous step loop: the loop acts in its own env, steps it, stores
the transition, then does the step's updates (``train.async_env`` off, no
env workers).

Each step: a new episode where the last one ended (reset with ``seed + k``
for episode k); the warm-up action or the actor's plus noise (normalised
units); the env's step; the transition into the replay buffer; the updates
(``Run.learn``); an evaluation every ``eval_every`` steps; at an episode's
end its row in episodes.csv and, past the next ``checkpoint_every``, a
checkpoint.
"""

import time

from ballbot_drake.training.evaluation import EvalResult
from ballbot_drake.training.run import Run


def run_steps(run: Run) -> EvalResult | None:
    """Steps until ``train.total_steps``; returns the last evaluation (None if none)."""
    algorithm, env, state, t = run.algorithm, run.env, run.state, run.config.train
    result, episode = None, None
    while state.step < t.total_steps:
        run.stop.check()
        tick = time.perf_counter()
        if episode is None:
            episode = run.new_episode()
        unit_action, noise = run.plan_action(state.step)
        if unit_action is None:
            unit_action = algorithm.act_unit(episode.obs, noise)
        next_obs, reward, terminated, truncated, info = env.step(
            algorithm.scale_action(unit_action))
        run.store(episode, unit_action, reward, next_obs, terminated)
        run.learn(state.step)
        run.step_done(tick)

        if state.step % t.eval_every == 0:
            result = run.evaluate()
        if terminated or truncated:
            run.end_episode(episode, info)
            episode = None
            run.maybe_checkpoint()
    return result
