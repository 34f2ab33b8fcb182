"""A gymnasium environment stepped in its own process, which can also act.

With ``train.async_env`` the simulation runs in a child process while the
training loop does its gradient updates on the other core.  The child acts
itself, with a NumPy copy of the actor (``numpy_actor.NumpyActor``), on the
observation it has just produced: the loop sends, ahead of time, what the
next step needs (the actor, when its weights have changed; the exploration
noise; or a fixed warm-up action) with ``act_async``, and collects the
transition, with the action taken, from ``act_wait``.  So the simulator goes
straight from one step to the next, without a round trip to the learner.

Ordering, as the loop uses it: the action of step t+1 comes from the actor
after the updates of step t+1 (which sample the replay buffer without
transition t, still in flight: one transition behind the sequential loop),
as if the loop had acted itself.  An act sent ahead of an episode's end is
dropped by the child (its env must be reset first; an actor sent with it is
kept); the loop takes back the random draws it made for it, so the random
streams stay those of the sequential loop.  Everything stays deterministic.

The child builds the env from its id and keyword arguments (a built Drake
env cannot be pickled); the parent keeps a copy of the spaces and asks the
child for anything else (``get_attr``).  Both sides poll the pipe briefly
before blocking on it (``SPIN_S``).  The child acts itself because a round
trip to the learner costs the simulator more than the actor does
(docs/training.md, "Speed options", has the timings).

The child may run with another malloc (``allocator``, from
``train.env_allocator``): Drake's contact step allocates a lot
(``ballbot_drake/allocator.py``; docs/time_step.md, "A faster malloc").
"""

import multiprocessing as mp
import os
import pickle
import signal
import time
import traceback
import weakref

import gymnasium as gym
import numpy as np

from ballbot_drake.actions import scale_action
from ballbot_drake.allocator import check_name, loaded, preloaded

# Waking a process blocked on a pipe costs a few hundred microseconds on
# virtual machines (more when the host is busy), as much as a tenth of a
# simulation step; both sides therefore poll for up to SPIN_S before they block.
SPIN_S = 0.02


def _wait(conn, spin_s: float = SPIN_S) -> None:
    deadline = time.perf_counter() + spin_s
    while not conn.poll(0.0):
        if time.perf_counter() > deadline:
            conn.poll(None)
            return


class HostError(Exception):
    """A request the env's host cannot serve (answered as an error)."""


def build_env(env_id, kwargs: dict):
    """``gym.make(env_id, **kwargs)``, or ``env_id(**kwargs)`` for a callable
    (a picklable factory, e.g. ``RandomizedEnv``, which has no gym id)."""
    if callable(env_id):
        return env_id(**kwargs)
    if env_id not in gym.registry:  # the Ballbot envs register when gym_env is imported
        # (imported here: training/ballbot.py imports torch, which the env's
        # process, that imports this module, does not need for other envs)
        from ballbot_drake.training.ballbot import import_envs

        import_envs(env_id)
    return gym.make(env_id, **kwargs)


class EnvHost:
    """An env and what acting in it needs, on the env's side: what the child
    process of ``SubprocessEnv`` runs, and the Ray actor of ``workers.RayEnv``.

    ``act`` returns None for an act sent ahead of its episode's end (dropped,
    see the module's docstring); misuse raises HostError."""

    def __init__(self, env_id, kwargs: dict):
        self.env = build_env(env_id, kwargs)
        self.actor = None  # a NumpyActor, sent with act
        # as the algorithms scale actions (OffPolicyAlgorithm.scale_action)
        self.low = np.asarray(self.env.action_space.low, dtype=np.float64)
        self.high = np.asarray(self.env.action_space.high, dtype=np.float64)
        self.obs, self.done = None, True  # the latest observation; whether its episode ended

    def spaces(self):
        return self.env.observation_space, self.env.action_space, self.env.spec, loaded()

    def act(self, new_actor, unit, noise):
        if new_actor is not None:  # kept even when the act is dropped
            self.actor = new_actor
        if self.obs is None:
            raise HostError("act before the first reset")
        if self.done:  # sent ahead for a step that will not come: the episode ended
            return None
        if unit is None and self.actor is None:
            raise HostError("act without an action needs an actor first")
        if unit is None:
            unit = self.actor.act_unit(self.obs, noise)
        result = self.step(scale_action(unit, self.low, self.high))
        return (unit, *result)

    def step(self, action):
        result = self.env.step(action)
        self.obs, self.done = result[0], bool(result[2] or result[3])
        return result

    def reset(self, seed, options):
        result = self.env.reset(seed=seed, options=options)
        self.obs, self.done = result[0], False
        return result

    def close(self) -> None:
        self.env.close()


def _worker(conn, env_id, kwargs: dict, cpu: int | None = None,
            spin_s: float = SPIN_S) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    try:
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
        host = EnvHost(env_id, kwargs)
    except BaseException as err:  # report it to the parent, which raises
        conn.send(("error", f"{type(err).__name__}: {err}"))
        conn.close()
        return
    conn.send(("ok", host.spaces()))
    try:
        while True:
            _wait(conn, spin_s)
            command, payload = conn.recv()
            try:
                if command == "act":
                    result = host.act(*payload)
                    if result is not None:  # a dropped act has no reply
                        conn.send(("ok", result))
                elif command == "step":
                    conn.send(("ok", host.step(payload)))
                elif command == "reset":
                    conn.send(("ok", host.reset(*payload)))
                elif command == "get_attr":
                    try:
                        value = host.env.get_wrapper_attr(payload)
                    except AttributeError:
                        conn.send(("missing", payload))
                        continue
                    try:
                        conn.send(("ok", value))
                    except (pickle.PicklingError, TypeError, AttributeError) as err:
                        conn.send(("error", f"attribute {payload!r} cannot be sent: {err}"))
                elif command == "close":
                    host.close()
                    conn.send(("ok", None))
                    return
                else:
                    conn.send(("error", f"unknown command {command!r}"))
            except HostError as err:
                conn.send(("error", str(err)))
    except (EOFError, KeyboardInterrupt):  # the parent went away, or Ctrl-C
        return
    except BaseException:
        conn.send(("error", traceback.format_exc(limit=3)))


class SubprocessEnv:
    """The subset of gym.Env the training loop uses, in a child process."""

    def __init__(self, env_id, cpu: int | None = None, allocator: str = "system",
                 spin_s: float = SPIN_S, **kwargs):
        """``env_id``: a gymnasium id, or a picklable callable that builds the
        env from ``kwargs`` (``build_env``).  ``cpu``: keep the child on this
        CPU (one of ``os.sched_getaffinity(0)``).
        ``allocator``: the child's malloc (``ballbot_drake.allocator``; one not
        installed gives a RuntimeWarning and the system's); ``self.allocator``
        is the one it runs with.  ``spin_s``: how long this side polls for a
        reply before it blocks (0 where the CPUs are all busy with envs, whose
        time a poll would take)."""
        if cpu is not None and cpu not in allowed_cpus():
            raise ValueError(f"CPU {cpu} is not among this process's {sorted(allowed_cpus())}")
        check_name(allocator)
        self._spin_s = float(spin_s)
        context = mp.get_context("spawn")  # Drake and torch dislike fork()
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_worker, args=(child, env_id, kwargs, cpu,
                                                                      self._spin_s),
                                        daemon=True)
        with preloaded(allocator):
            self._process.start()
        child.close()
        # However this object goes (closed, dropped after an error), the child
        # and the pipe go with it.
        self._finalizer = weakref.finalize(self, _stop_child, self._process, self._conn)
        self._queued = []  # "step" or "act" for each reply still to come, oldest first
        self._episode_over = False  # an act's episode ended: reset before the next act
        self.closed = False
        self.observation_space, self.action_space, self.spec, self.allocator = self._receive()

    def _receive(self):
        try:
            _wait(self._conn, self._spin_s)
            status, payload = self._conn.recv()
        except (EOFError, OSError):  # the child's end of the pipe closed
            self._died()
        if status == "missing":
            raise AttributeError(payload)
        if status != "ok":  # one reply for one request: the queue stays in step
            raise RuntimeError(f"the environment process failed: {payload}")
        return payload

    def _died(self):
        self._queued.clear()
        self._process.join(timeout=1)
        raise RuntimeError("the environment process died (exit code "
                           f"{self._process.exitcode})") from None

    def _send(self, message) -> None:
        try:
            self._conn.send(message)
        except OSError:  # BrokenPipeError: the child is gone
            self._died()

    def _next_reply(self, kind: str):
        if not self._queued or self._queued[0] != kind:
            raise RuntimeError(f"no {kind} in flight (in flight: {self._queued})")
        try:
            result = self._receive()  # an interrupt here leaves it queued, for close()
        except RuntimeError:  # answered by an error (or the child died: queue cleared)
            if self._queued:
                self._queued.pop(0)
            raise
        self._queued.pop(0)
        first = 1 if kind == "act" else 0  # an act's reply starts with the action taken
        done = result[first + 2] or result[first + 3]  # terminated or truncated
        if done:  # the child drops the acts sent ahead of this episode's end
            self._queued = [k for k in self._queued if k != "act"]
            self._episode_over = True
        return result

    def _drain(self) -> None:
        """Collects (and drops) the replies still in flight."""
        while self._queued:
            self._next_reply(self._queued[0])

    def reset(self, *, seed=None, options=None):
        self._drain()  # steps still in flight are abandoned with their episode
        self._send(("reset", (seed, options)))
        result = self._receive()
        self._episode_over = False
        return result

    def step_async(self, action) -> None:
        self._send(("step", action))
        self._queued.append("step")

    def step_wait(self):
        return self._next_reply("step")

    def step(self, action):
        self.step_async(action)
        return self.step_wait()

    # ---- acting in the child ---------------------------------------------

    def act_async(self, actor=None, unit_action=None, noise=None) -> None:
        """Queues one step for the child, which first keeps ``actor`` (a
        ``NumpyActor``) if given, then steps with ``unit_action`` (in [-1, 1])
        if given, else with its actor's action on its latest observation plus
        ``noise``; the action is scaled to the action space as the algorithms do.
        Sent ahead of an episode's end, it is dropped (see the module's
        docstring)."""
        if self._episode_over:
            raise RuntimeError("act_async after the episode's end: reset first")
        self._send(("act", (actor, unit_action, noise)))
        self._queued.append("act")

    def act_wait(self):
        """(unit_action, obs, reward, terminated, truncated, info) of the oldest act."""
        return self._next_reply("act")

    def get_wrapper_attr(self, name: str):
        if name in ("observation_space", "action_space", "spec"):
            return getattr(self, name)
        if self._queued:
            raise RuntimeError(f"get_wrapper_attr({name!r}) with steps in flight: collect "
                               "them first (step_wait / act_wait)")
        self._send(("get_attr", name))
        return self._receive()

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._drain()
            self._send(("close", None))
            self._receive()
        except RuntimeError:  # it failed or died: nothing left to close
            pass
        self._process.join(timeout=10)  # it exits after replying to "close"
        self._finalizer()


def allowed_cpus() -> set[int]:
    """The CPUs this process may run on (empty where the OS cannot say or pin)."""
    if not hasattr(os, "sched_getaffinity"):  # macOS, Windows
        return set()
    return set(os.sched_getaffinity(0))


def _stop_child(process, conn) -> None:
    """Ends the child (if it still runs) and the pipe."""
    if process.is_alive():
        process.kill()
        process.join(timeout=10)
    conn.close()
