"""The pipelined step loop (``train.async_env``): the env steps, and acts, in
its own process (``remote_env.SubprocessEnv``) while the loop does the
updates.

The loop sends each step's orders (the warm-up action, or the noise for the
actor's, with a NumPy copy of the actor when its weights changed) one step
ahead, so the simulator goes straight from one step to the next.  The
updates of step t+1 run while step t simulates, on the replay buffer
without transition t (one behind the synchronous loop).  A step sent ahead
of an episode's end does not come: the random draws made for it are taken
back (``_rewind``), so the random streams stay those of the synchronous
loop; so is one abandoned by Ctrl-C.
"""

import time

from ballbot_drake.training.evaluation import EvalResult
from ballbot_drake.training.run import Run


def run_steps(run: Run) -> EvalResult | None:
    """Steps until ``train.total_steps``; returns the last evaluation (None if none)."""
    env, state, t = run.env, run.state, run.config.train
    result, episode = None, None
    sent_ahead = False  # the next step's action is already with the env
    noise_state = None  # the random states from before the draws for that step
    sent_version = None  # the actor weights the env process has
    try:
        while state.step < t.total_steps:
            run.stop.check()
            tick = time.perf_counter()
            if episode is None:
                episode = run.new_episode()
            if not sent_ahead:
                sent_version = _send_action(run, state.step, sent_version)
            run.learn(state.step + 1)  # (the buffer: one behind)
            sent_ahead = state.step + 1 < t.total_steps
            if sent_ahead:  # the env goes on to it at once, unless the episode ends
                noise_state = _random_state(run)
                sent_version = _send_action(run, state.step + 1, sent_version)
            unit_action, next_obs, reward, terminated, truncated, info = env.act_wait()
            if sent_ahead and (terminated or truncated):  # that step will not come
                _rewind(run, noise_state)
                sent_ahead = False
            run.store(episode, unit_action, reward, next_obs, terminated)
            run.step_done(tick)

            if state.step % t.eval_every == 0:
                result = run.evaluate()
            if terminated or truncated:
                run.end_episode(episode, info)
                episode = None
                run.maybe_checkpoint()
    except KeyboardInterrupt:
        if sent_ahead:  # the step sent ahead is abandoned (a resumed run starts anew)
            _rewind(run, noise_state)
        raise
    return result


def _send_action(run: Run, at_step: int, sent_version):
    """What step ``at_step`` does, to the env process (with the actor when its
    weights changed since ``sent_version``); returns the version the env
    process has now."""
    algorithm = run.algorithm
    unit, noise = run.plan_action(at_step)
    actor = None
    if unit is None and sent_version != algorithm.actor_version:
        actor, sent_version = algorithm.remote_actor(), algorithm.actor_version
    run.env.act_async(actor, unit, noise)
    return sent_version


def _random_state(run: Run):
    """The random states a step's draws change, for ``_rewind``."""
    return (run.algorithm.noise.state_dict(),
            run.env.action_space.np_random.bit_generator.state)


def _rewind(run: Run, point) -> None:
    """Takes back the random draws made for a step that did not come."""
    run.algorithm.noise.load_state_dict(point[0])
    run.env.action_space.np_random.bit_generator.state = point[1]
