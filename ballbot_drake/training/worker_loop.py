"""The step loop on many environment workers (``train.env_workers`` N >= 1):
rounds over the workers of an ``EnvPool`` (training/workers.py).

In each round every worker has a step in flight and ``SEND_AHEAD`` more
queued; the updates for the round's steps run meanwhile; then one
transition from each worker goes into the buffer, in worker order.
Evaluations and checkpoints come between rounds.  Each worker's episodes
draw from their own random streams (``workers.Lane``), so nothing depends on
which worker answers first.
"""

import os
import time

from ballbot_drake.training.evaluation import EvalResult
from ballbot_drake.training.run import Run
from ballbot_drake.training.workers import Lane

# The steps each worker has queued beyond the one it takes, slack so that a
# worker held up for a moment (a contact-heavy step, the learner on its CPU)
# does not hold up the round (docs/training.md, "Many workers").  A queued
# step's action comes from the actor of the round it was sent in, at most
# SEND_AHEAD + 1 rounds old.
SEND_AHEAD = 8


def run_steps(run: Run) -> EvalResult | None:
    """Rounds until ``train.total_steps`` on ``run.env``, an EnvPool; returns the
    last evaluation (None if there was none).  With ``pool.loop_turns`` the
    loop is on CPU ``turns[r % len]`` in round r."""
    pool = run.env
    lanes = [Lane(worker) for worker in pool.workers]
    turns = pool.loop_turns  # the CPUs the loop takes in turn (empty: not pinned)
    affinity = os.sched_getaffinity(0) if turns else None
    try:
        return _rounds(run, lanes, turns)
    finally:
        if affinity is not None:
            os.sched_setaffinity(0, affinity)


def _rounds(run: Run, lanes: list[Lane], turns: list[int]) -> EvalResult | None:
    algorithm, state, t = run.algorithm, run.state, run.config.train
    result = None
    cache = {}  # the NumPy actor of the current weights, built once a round

    def send(lane, outstanding: int) -> None:
        unit, noise = lane.plan(algorithm, state.step + outstanding)
        actor = None
        if unit is None and lane.version != algorithm.actor_version:
            if cache.get("version") != algorithm.actor_version:
                cache.update(version=algorithm.actor_version, actor=algorithm.remote_actor())
            actor, lane.version = cache["actor"], algorithm.actor_version
        lane.worker.act_async(actor, unit, noise)
        lane.in_flight += 1

    rounds = 0
    while state.step < t.total_steps:
        run.stop.check()
        tick = time.perf_counter()
        if turns:
            os.sched_setaffinity(0, {turns[rounds % len(turns)]})
        rounds += 1
        outstanding = sum(lane.in_flight for lane in lanes)
        for lane in lanes:  # a new episode where one ended; a step for every idle worker
            if lane.in_flight == 0 and state.step + outstanding < t.total_steps:
                if lane.need_reset:
                    lane.start(t.seed, state.episodes_started, algorithm,
                               run.reset_options(state.episodes_started))
                    state.episodes_started += 1
                send(lane, outstanding)
                outstanding += 1
        busy = [lane for lane in lanes if lane.in_flight > 0]
        for k in range(len(busy)):  # the round's updates, while the workers simulate
            run.learn(state.step + k + 1)
        for lane in busy:  # the next steps sent ahead, so each worker goes straight on
            while lane.in_flight <= SEND_AHEAD and state.step + outstanding < t.total_steps:
                send(lane, outstanding)
                outstanding += 1
        evaluated_before = state.step // t.eval_every
        for lane in busy:  # the transitions, in worker order
            unit, next_obs, reward, terminated, truncated, info = lane.worker.act_wait()
            lane.in_flight -= 1
            run.store(lane, unit, reward, next_obs, terminated)
            if terminated or truncated:  # an act sent ahead of this end is dropped
                outstanding -= lane.in_flight
                lane.in_flight, lane.need_reset = 0, True
                run.end_episode(lane, info)
        run.step_done(tick, len(busy))
        if state.step // t.eval_every > evaluated_before:
            result = run.evaluate()
        run.maybe_checkpoint()  # between rounds: the workers mid-episode
    return result
