"""Training on many environment workers: ``train.env_workers`` N >= 1.

``EnvPool`` holds N environments, each in a process of its own
(``SubprocessEnv``, backend "process") or in a Ray actor (``RayEnv``,
backend "ray", on this machine or on a cluster at ``train.ray_address``).
Each worker acts itself, with the NumPy copy of the actor the loop sends it
when the weights change (as ``train.async_env`` does for one env), so a
worker goes from one step to the next without a round trip to the learner.

The loop (``worker_loop``) collects in rounds: every worker has one step
in flight (and ``worker_loop.SEND_AHEAD`` more queued); the learner does
the updates for the round's steps meanwhile, then takes the workers'
transitions in worker order into the one replay buffer.  Nothing depends on which worker
answers first, so a run is reproducible from its seed for any N.

Each episode has its own random stream, drawn from the run's seed and the
episode's number (``episode_rng``): its exploration noise (and warm-up
actions) are the same whichever worker runs it.  Episode k is reset with
``seed + k``, as in the single-env loop.  So while the actions do not
depend on the actor (the warm-up), N workers store the same transitions as
one, in another order.  Once the actor acts they differ: with N workers a
step's action comes from an actor that has seen fewer updates per step of
its own episode (N steps are taken per round of updates), and the updates
sample a buffer filled in another order.  Nor are they the transitions of
the single-env loop (``env_workers`` 0), whose noise is one stream for the
whole run.

A checkpoint is written between rounds, when the workers are in the middle
of their episodes; a run resumed from it starts a new episode in each
worker (the next seeds).  The transitions already stored are kept.
"""

from __future__ import annotations

import numpy as np

from ballbot_drake.cells import CellsError, start_ray
from ballbot_drake.training.ballbot import training_env_factory
from ballbot_drake.training.errors import TrainingError
from ballbot_drake.training.noise import plan_action
from ballbot_drake.training.remote_env import SPIN_S, EnvHost, SubprocessEnv, allowed_cpus


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The random stream of episode ``episode`` of a run seeded ``seed``: the
    episode-th child of the third child of SeedSequence(seed) (the loop's
    replay buffer and noise streams are its first two)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2, episode)))


class _RayEnvActor:
    """The Ray actor: an ``EnvHost`` (acts dropped after an episode's end
    return None)."""

    def __init__(self, env_id, kwargs):
        self.host = EnvHost(env_id, kwargs)

    def spaces(self):
        return self.host.spaces()

    def act(self, actor, unit, noise):
        return self.host.act(actor, unit, noise)

    def reset(self, seed, options):
        return self.host.reset(seed, options)

    def close(self):
        self.host.close()


class RayEnv:
    """``SubprocessEnv``'s reset / act_async / act_wait / close on a Ray actor.

    A Ray actor runs the calls of one caller in the order they were made, so
    an act sent ahead of an episode's end runs (and is dropped) before the
    next reset, as in the child process."""

    def __init__(self, env_id, kwargs: dict):
        import ray  # (optional: pip install '.[ray]')

        self._ray = ray
        self._actor = ray.remote(num_cpus=1)(_RayEnvActor).remote(env_id, kwargs)
        self._pending = []  # the refs of the acts in flight, oldest first
        self.closed = False
        self.observation_space, self.action_space, self.spec, self.allocator = self._get(
            self._actor.spaces.remote())

    def _get(self, ref):
        try:
            return self._ray.get(ref)
        except self._ray.exceptions.RayError as err:
            first = (str(err).strip().splitlines() or [type(err).__name__])[-1]
            raise RuntimeError(f"the environment's Ray actor failed: {first[:300]}") from None

    def reset(self, *, seed=None, options=None):
        self._pending.clear()  # acts still in flight are abandoned with their episode
        return self._get(self._actor.reset.remote(seed, options))

    def act_async(self, actor=None, unit_action=None, noise=None) -> None:
        self._pending.append(self._actor.act.remote(actor, unit_action, noise))

    def act_wait(self):
        if not self._pending:
            raise RuntimeError("no act in flight")
        result = self._get(self._pending.pop(0))
        if result is None:
            raise RuntimeError("an act was dropped: it was sent after its episode's end")
        if result[3] or result[4]:  # the acts sent ahead of this end are dropped
            self._pending.clear()
        return result

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._get(self._actor.close.remote())
        except RuntimeError:
            pass
        self._ray.kill(self._actor)


class EnvPool:
    """N training environments (see the module's docstring); the spaces are
    the first one's.  ``close`` ends them all (and a Ray started here)."""

    def __init__(self, config):
        t = config.train
        n, backend = t.env_workers, t.backend  # checked by validate_training_config
        env_id, kwargs = training_env_factory(config)
        self.workers: list = []
        self.loop_cpu = None  # the CPU the loop keeps to (None: any)
        self.loop_turns = []  # the CPUs it takes in turn, a round each (empty: not so)
        self._ray_started = False
        try:
            if backend == "ray":
                self._start_ray(n, t.ray_address)
                self.workers = [RayEnv(env_id, kwargs) for _ in range(n)]
            else:
                # With pin_cpus the workers keep to the allowed CPUs from the last
                # down.  The loop keeps to the first while that leaves one to it;
                # where the workers take every CPU, it takes each in turn, a round
                # on each (sharing one CPU for good would slow that CPU's worker,
                # and in rounds the others wait for it), and does not poll for
                # replies (a poll takes a worker's time).
                cpus = sorted(allowed_cpus())
                pin = t.pin_cpus and len(cpus) >= 2
                spin = SPIN_S if n < len(cpus) else 0.0
                for i in range(n):
                    cpu = cpus[-1 - i % len(cpus)] if pin else None
                    self.workers.append(SubprocessEnv(env_id, cpu=cpu, allocator=t.env_allocator,
                                                      spin_s=spin, **kwargs))
                self.loop_cpu = cpus[0] if pin and n < len(cpus) else None
                if pin and n >= len(cpus):
                    self.loop_turns = cpus
        except BaseException:
            self.close()
            raise
        first = self.workers[0]
        self.observation_space, self.action_space = first.observation_space, first.action_space
        self.spec, self.allocator = first.spec, first.allocator

    def _start_ray(self, n: int, address: str) -> None:
        try:
            import ray  # noqa: F401  (optional: pip install '.[ray]')
        except ImportError:
            raise TrainingError("train.backend ray needs Ray: pip install '.[ray]'") from None
        try:
            self._ray_started = start_ray(n, address or None)
        except CellsError as err:
            raise TrainingError(str(err)) from None

    def __len__(self) -> int:
        return len(self.workers)

    def get_wrapper_attr(self, name: str):
        if name in ("observation_space", "action_space", "spec"):
            return getattr(self, name)
        raise AttributeError(name)

    def close(self) -> None:
        for worker in self.workers:
            try:
                worker.close()
            except Exception:  # one that failed is closed as far as it goes
                pass
        self.workers = []
        if self._ray_started:
            import ray  # (optional; imported here only when this pool started it)

            ray.shutdown()
            self._ray_started = False


class Lane:
    """The loop's book of one worker: its episode, its stream, what is in flight."""

    def __init__(self, worker):
        self.worker = worker
        self.need_reset = True
        self.obs = None
        self.rng = None  # episode_rng of its episode
        self.noise = None  # the episode's exploration noise process
        self.in_flight = 0  # acts sent and not yet collected (a dropped one included)
        self.version = None  # the actor weights the worker has
        self.ep_return, self.ep_length = 0.0, 0

    def start(self, seed: int, episode: int, agent, options: dict | None = None) -> None:
        """Resets the worker for episode ``episode`` (reset seed ``seed + episode``,
        reset ``options``: the curriculum's start, or None)."""
        self.obs, _ = self.worker.reset(seed=seed + episode, options=options)
        self.rng = episode_rng(seed, episode)
        self.noise = agent.make_noise(self.rng)
        self.need_reset, self.in_flight = False, 0
        self.ep_return, self.ep_length = 0.0, 0

    def plan(self, agent, at_step: int):
        """(fixed unit action, None) in the warm-up, else (None, noise): as the
        single-env loop, from the episode's own stream."""
        return plan_action(agent, at_step, self.noise,
                           lambda: self.rng.uniform(-1.0, 1.0, agent.act_dim))
