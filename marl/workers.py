"""Where an :class:`~marl.envgroup.EnvGroup` runs: in the learner's process or in a child process.

Both answer the same commands (the group's method names) with ``send`` /
``receive`` / ``request``. A child that dies, or takes longer than its
timeout, raises :class:`WorkerFailure` in the learner, which replaces it
(:class:`marl.collector.Collector`). :mod:`marl.ray_backend` offers the same
interface as a Ray actor.
"""

from __future__ import annotations

import multiprocessing as mp

import torch

from marl.envgroup import EnvGroup


class WorkerFailure(RuntimeError):
    """A worker died, hung, or raised while stepping."""


def _worker_main(conn, scenario: str, n_envs: int, env_kwargs: dict, run_seed: int, env_offset: int) -> None:
    torch.set_num_threads(1)
    group = EnvGroup(scenario, n_envs, env_kwargs, run_seed, env_offset)
    conn.send(("ready", None))
    try:
        while True:
            command, payload = conn.recv()
            if command == "close":
                break
            try:
                answer = getattr(group, command)(*payload)
            except Exception as error:  # reported to the learner, which restarts this worker
                conn.send(("error", f"{type(error).__name__}: {error}"))
                continue
            conn.send(("ok", answer))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        group.close()


class LocalWorker:
    """Envs stepped in the learner's own process (``num_workers=0``)."""

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict, run_seed: int = 0, env_offset: int = 0) -> None:
        self.group = EnvGroup(scenario, n_envs, env_kwargs, run_seed, env_offset)
        self.pid = None

    def send(self, command: str, *payload) -> None:
        self._answer = getattr(self.group, command)(*payload)

    def receive(self, timeout: float | None = None):
        return self._answer

    def request(self, command: str, *payload, timeout: float | None = None):
        self.send(command, *payload)
        return self.receive(timeout)

    def close(self, wait_s: float = 5.0) -> None:
        """Close the envs (``wait_s``: unused, the same signature as :meth:`ProcessWorker.close`)."""
        self.group.close()


class ProcessWorker:
    """Envs stepped in a child process, answering over a pipe."""

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict, run_seed: int = 0, env_offset: int = 0,
                 start_timeout: float = 120.0) -> None:
        context = mp.get_context("spawn")
        self._conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, scenario, n_envs, env_kwargs, run_seed, env_offset),
                                       daemon=True)
        self.process.start()
        child.close()
        self.receive(start_timeout)

    @property
    def pid(self) -> int:
        return self.process.pid

    def receive(self, timeout: float | None = None):
        try:
            if not self._conn.poll(timeout):
                raise WorkerFailure(f"worker {self.pid} did not answer within {timeout} s")
            status, answer = self._conn.recv()
        except (EOFError, ConnectionError, OSError) as error:
            raise WorkerFailure(f"worker {self.pid} died ({type(error).__name__})") from None
        if status == "error":
            raise WorkerFailure(f"worker {self.pid} failed: {answer}")
        return answer

    def send(self, command: str, *payload) -> None:
        try:
            self._conn.send((command, payload))
        except (BrokenPipeError, ConnectionError, OSError):
            raise WorkerFailure(f"worker {self.pid} died") from None

    def request(self, command: str, *payload, timeout: float | None = None):
        self.send(command, *payload)
        return self.receive(timeout)

    def close(self, wait_s: float = 5.0) -> None:
        """Ask the child to stop; kill it if it has not within ``wait_s`` (0: a busy child is killed at once)."""
        try:
            self._conn.send(("close", ()))
        except (BrokenPipeError, ConnectionError, OSError):
            pass
        self.process.join(timeout=wait_s)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=5)
        self._conn.close()
