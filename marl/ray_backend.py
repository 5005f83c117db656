"""Rollout workers as Ray actors (``--backend ray``), for one machine or a cluster.

Each worker is an actor holding an :class:`~marl.envgroup.EnvGroup`: the same
envs and commands as a local worker process, so for the same seeds and worker
count the learner sees the same experience on either backend. Actors are
created with ``max_restarts=-1``: when one dies (its process crashes or its
node goes away) Ray restarts it; the learner then drops that worker's partial
trajectories and gives the restarted actor fresh episodes, as with a local
worker. The learner stays in the driver process and sends its new weights
with the first chunk after each update.
"""

from __future__ import annotations

import time

from marl.workers import WorkerFailure

_ACTOR_CLASS = None


def _actor_class():
    global _ACTOR_CLASS
    if _ACTOR_CLASS is None:
        import ray

        from marl.envgroup import EnvGroup

        @ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=0)
        class EnvGroupActor:
            def __init__(self, scenario: str, n_envs: int, env_kwargs: dict, run_seed: int, env_offset: int) -> None:
                import torch

                torch.set_num_threads(1)
                self.group = EnvGroup(scenario, n_envs, env_kwargs, run_seed, env_offset)

            def call(self, command: str, payload: tuple):
                return getattr(self.group, command)(*payload)

            def pid(self) -> int:
                import os

                return os.getpid()

            def ping(self) -> bool:
                return True

        _ACTOR_CLASS = EnvGroupActor
    return _ACTOR_CLASS


def ensure_ray(address: str | None) -> None:
    """Connect to ``address`` (a running cluster, e.g. ``ray://head:10001`` or ``auto``) or start a local Ray."""
    try:
        import ray
    except ImportError as error:
        raise ImportError("the ray backend needs Ray: pip install 'lcmsp-football[ray]'") from error
    if not ray.is_initialized():
        if address:
            ray.init(address=address, ignore_reinit_error=True)
        else:
            ray.init(ignore_reinit_error=True, include_dashboard=False)


class RayWorker:
    """One rollout worker as a Ray actor, with the interface of ``ProcessWorker``."""

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict, run_seed: int = 0, env_offset: int = 0,
                 start_timeout: float = 300.0) -> None:
        import ray

        self._ray = ray
        self.actor = _actor_class().remote(scenario, n_envs, env_kwargs, run_seed, env_offset)
        self._pending = None
        self.recover(start_timeout)

    @property
    def pid(self) -> int:
        return self._pid

    def send(self, command: str, *payload) -> None:
        self._pending = self.actor.call.remote(command, payload)

    def receive(self, timeout: float | None = None):
        ray = self._ray
        try:
            return ray.get(self._pending, timeout=timeout)
        except ray.exceptions.GetTimeoutError:
            raise WorkerFailure(f"ray worker {self._pid} did not answer within {timeout} s") from None
        except (ray.exceptions.RayActorError, ray.exceptions.ActorUnavailableError) as error:
            raise WorkerFailure(f"ray worker {self._pid} died ({type(error).__name__})") from None
        except ray.exceptions.RayTaskError as error:
            raise WorkerFailure(f"ray worker {self._pid} failed: {error.cause!r}") from None

    def request(self, command: str, *payload, timeout: float | None = None):
        self.send(command, *payload)
        return self.receive(timeout)

    def recover(self, timeout: float = 300.0) -> None:
        """Wait until Ray has (re)started the actor; its envs are then new and need a reset."""
        ray, deadline = self._ray, time.monotonic() + timeout
        while True:
            try:
                self._pid = ray.get(self.actor.pid.remote(), timeout=max(deadline - time.monotonic(), 1.0))
                return
            except (ray.exceptions.RayActorError, ray.exceptions.ActorUnavailableError,
                    ray.exceptions.GetTimeoutError) as error:
                if time.monotonic() > deadline:
                    raise WorkerFailure(f"ray did not restart the worker within {timeout} s ({error})") from None
                time.sleep(0.5)

    def restart(self) -> None:
        """Have Ray restart the actor (a hung one is killed first), then wait for it."""
        try:
            self._ray.kill(self.actor, no_restart=False)
        except Exception:  # already dead: Ray is restarting it
            pass
        self.recover()

    def close(self, wait_s: float = 5.0) -> None:
        """Kill the actor at once (``wait_s``: unused, the same signature as ``ProcessWorker.close``)."""
        try:
            self._ray.kill(self.actor, no_restart=True)
        except Exception:  # already gone
            pass
