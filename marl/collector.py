"""Collecting experience: the workers' chunks gathered into batches for PPO.

A :class:`Collector` starts ``num_workers`` workers (:mod:`marl.workers`, or
Ray actors with ``backend="ray"``), each holding an
:class:`~marl.envgroup.EnvGroup` of ``envs_per_worker`` envs, and asks each for
a chunk of ``trajectory_length`` steps per update: :meth:`Collector.dispatch`
hands out the work and returns, :meth:`Collector.gather` waits for it, so the
learner can update while the workers step (``rollout.overlap``).

A worker that dies, or takes more than ``step_timeout_s`` per step of a chunk, is replaced by
a new process with fresh episodes; its chunk is dropped, with a warning, and
training goes on.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, fields
from typing import Callable, Mapping

import numpy as np
import torch

from marl.adapters import EpisodeSummary
from marl.envgroup import SELF, ChunkPart
from marl.networks import StyleActorCritic
from marl.ppo import Batch
from marl.workers import LocalWorker, ProcessWorker, WorkerFailure


@dataclass
class Chunk:
    """One chunk of transitions of the learner's slots, flattened, plus the episodes that ended in it."""

    batch: Batch
    episodes: list[tuple[str, EpisodeSummary]] = field(default_factory=list)  # (opponent name, summary)
    agent_steps: int = 0
    dropped: int = 0
    wall_seconds: float = 0.0
    """From sending the work to the last worker's answer."""
    worker_seconds: list[float] = field(default_factory=list)
    """Each answering worker's own time for its part (the rest of ``wall_seconds`` it waited)."""
    wait_seconds: float = 0.0
    """The part of ``wall_seconds`` the learner spent in :meth:`Collector.gather`, waiting for the answers."""
    version: int = 0
    """The learner's update count when the chunk was dispatched: the weights that acted had that many updates."""


@dataclass
class _InFlight:
    started: float
    failed: dict[int, Exception]
    version: int
    length: int



class Collector:
    """Runs the workers and gathers their chunk parts into chunks for PPO."""

    def __init__(self, scenario: str, num_workers: int, envs_per_worker: int, seed: int,
                 env_kwargs: dict | None = None, step_timeout_s: float = 2.0,
                 backend: str = "local", ray_address: str = "") -> None:
        if backend not in ("local", "ray"):
            raise ValueError(f"rollout backend must be 'local' or 'ray', got {backend!r}")
        if backend == "ray":
            from marl.ray_backend import ensure_ray

            ensure_ray(ray_address or None)
        self.backend = backend
        self.scenario = scenario
        self.seed = seed
        self.env_kwargs = dict(env_kwargs or {})
        self.step_timeout_s = step_timeout_s
        self.envs_per_worker = envs_per_worker
        self._local = num_workers == 0 and backend == "local"
        self._n_workers = max(num_workers, 1)
        self.num_envs = self._n_workers * envs_per_worker
        self.workers = [self._spawn(w) for w in range(self._n_workers)]
        shape = self.workers[0].request("describe", timeout=60.0)
        self.n_slots, self.obs_dim, self.style_dim = shape["n_slots"], shape["obs_dim"], shape["style_dim"]
        self.n_actions, self.n_ids, self.state_dim = shape["n_actions"], shape["n_ids"], shape["state_dim"]
        self.slot_ids, self.slot_team = np.asarray(shape["slot_ids"]), np.asarray(shape["slot_team"])
        self.term_names = tuple(shape["term_names"])
        self.env_version = int(self.env_kwargs.get("env_version", 0))
        self.boundary = 0
        self._restarts = 0
        self._sent_version = [-1] * self._n_workers
        self._sent_snapshots: list[set[str]] = [set() for _ in range(self._n_workers)]
        self.opponents: list[str] = [SELF] * self.num_envs  # who plays team_1 in each env's current episode
        self.pending: list[str] = [SELF] * self.num_envs  # ... and in its next one
        self._in_flight: _InFlight | None = None

    def _spawn(self, worker: int):
        args = (self.scenario, self.envs_per_worker, self.env_kwargs, self.seed, worker * self.envs_per_worker)
        if self._local:
            return LocalWorker(*args)
        if self.backend == "ray":
            from marl.ray_backend import RayWorker

            return RayWorker(*args)
        return ProcessWorker(*args)

    def _envs_of(self, worker: int) -> range:
        return range(worker * self.envs_per_worker, (worker + 1) * self.envs_per_worker)

    def start(self, boundary: int, opponents: list[str], pending: list[str]) -> None:
        """Start fresh episodes in every env (at a checkpoint boundary)."""
        if self._in_flight is not None:
            raise RuntimeError("a chunk is in flight; gather() it before starting fresh episodes")
        self.boundary = boundary
        self.opponents, self.pending = list(opponents), list(pending)
        for worker in range(self._n_workers):
            self._start_worker(worker)

    def _start_worker(self, worker: int) -> None:
        envs = self._envs_of(worker)
        self.workers[worker].request("start", self.boundary, self._restarts, [self.opponents[e] for e in envs],
                                     [self.pending[e] for e in envs], timeout=60.0)

    def _restart(self, worker: int, error: Exception) -> None:
        warnings.warn(f"rollout worker {worker} failed ({error}); restarting it and dropping its partial trajectories",
                      RuntimeWarning, stacklevel=3)
        self._restarts += 1
        if hasattr(self.workers[worker], "restart"):  # Ray restarts its own actors
            self.workers[worker].restart()
        else:
            try:
                self.workers[worker].close()
            except Exception:  # it is already broken; a new one replaces it
                pass
            self.workers[worker] = self._spawn(worker)
        self._sent_version[worker] = -1
        self._sent_snapshots[worker] = set()
        self._start_worker(worker)

    def collect(self, net: StyleActorCritic, length: int, gamma: float, lam: float, sample_seed: int,
                snapshots: Mapping[str, dict], next_opponent: Callable[[], str], version: int = 0,
                style_weights: dict[str, float] | None = None) -> Chunk:
        """``length`` steps of every env, acted by ``net``; its weights are resent when ``version`` changes.

        ``snapshots`` are the past opponents by name; ``next_opponent()`` draws the
        opponent of a new episode (the first two new episodes of each env in the chunk
        draw from it; 5v5 episodes last 3,000 steps, so later ones do not occur).
        The same as :meth:`dispatch` then :meth:`gather`.
        """
        self.dispatch(net, length, gamma, lam, sample_seed, snapshots, next_opponent, version, style_weights)
        return self.gather(snapshots)

    @property
    def in_flight(self) -> bool:
        """Work has been handed to the workers and not gathered yet."""
        return self._in_flight is not None

    def dispatch(self, net: StyleActorCritic, length: int, gamma: float, lam: float, sample_seed: int,
                 snapshots: Mapping[str, dict], next_opponent: Callable[[], str], version: int = 0,
                 style_weights: dict[str, float] | None = None) -> None:
        """Hand every worker its part of a chunk (see :meth:`collect`) and return at once.

        The weights are copied as they are now: the learner may update ``net`` while
        the workers step (``rollout.overlap``). :meth:`gather` waits for the answers.
        """
        from marl.checkpoint import network_meta

        if self._in_flight is not None:
            raise RuntimeError("a chunk is already in flight; gather() it before dispatching another")
        meta = network_meta(net, self.scenario, net.config, self.state_dim, self.env_version)
        upcoming = [[next_opponent() for _ in range(2)] for _ in range(self.num_envs)]
        weights = net.state_dict()  # a pipe or Ray copies it at send; a local worker steps at once
        started = time.perf_counter()
        failed: dict[int, Exception] = {}
        for worker in range(self._n_workers):
            envs = list(self._envs_of(worker))
            needed = {name for e in envs for name in (self.opponents[e], self.pending[e], *upcoming[e])}
            needed &= set(snapshots)
            opponents = {name: None if name in self._sent_snapshots[worker] else snapshots[name] for name in needed}
            send_weights = weights if self._sent_version[worker] != version else None
            seed = int(np.random.SeedSequence([sample_seed, worker]).generate_state(1)[0])
            try:
                self.workers[worker].send("collect", meta, version, send_weights, opponents, length, gamma, lam,
                                          seed, [upcoming[e] for e in envs], style_weights)
            except WorkerFailure as error:
                failed[worker] = error
                continue
            self._sent_snapshots[worker] = needed
        self._in_flight = _InFlight(started, failed, version, length)

    def gather(self, snapshots: Mapping[str, dict]) -> Chunk:
        """The chunk of the last :meth:`dispatch`, once every worker has answered (or failed and been replaced).

        ``snapshots``: the opponent pool as it is now (a replaced worker's envs are only
        given opponents still in it).
        """
        if self._in_flight is None:
            raise RuntimeError("nothing in flight; dispatch() a chunk first")
        flight, self._in_flight = self._in_flight, None
        waited = time.perf_counter()
        failed = flight.failed
        parts: list[ChunkPart] = []
        for worker in range(self._n_workers):
            if worker in failed:
                continue
            try:
                part = self.workers[worker].receive(self.step_timeout_s * flight.length)
            except WorkerFailure as error:
                failed[worker] = error
                continue
            self._sent_version[worker] = flight.version
            for offset, env in enumerate(self._envs_of(worker)):
                self.opponents[env], self.pending[env] = part.opponents[offset], part.pending[offset]
            parts.append(part)
        for worker, error in failed.items():
            evicted = self._evicted(snapshots)
            for env in self._envs_of(worker):  # a new worker can only be given opponents still in the pool
                if self.opponents[env] in evicted:
                    self.opponents[env] = SELF
                if self.pending[env] in evicted:
                    self.pending[env] = SELF
            self._restart(worker, error)
        chunk = Chunk(batch=_batch_of([p.arrays for p in parts]), dropped=len(failed) * self.envs_per_worker)
        chunk.episodes = [episode for part in parts for episode in part.episodes]
        chunk.agent_steps = len(chunk.batch)
        end = time.perf_counter()
        chunk.wall_seconds = end - flight.started
        chunk.wait_seconds = end - waited
        chunk.worker_seconds = [part.seconds for part in parts]
        chunk.version = flight.version
        return chunk

    def _evicted(self, snapshots: Mapping[str, dict]) -> set[str]:
        return {name for name in self.opponents + self.pending
                if name != SELF and not name.startswith("builtin") and name not in snapshots}

    def close(self) -> None:
        """Stop the workers; a chunk still in flight is dropped (its workers are stopped without waiting)."""
        busy, self._in_flight = self._in_flight is not None, None
        for worker in self.workers:
            worker.close(wait_s=0.0 if busy else 5.0)


def _batch_of(parts: list[dict]) -> Batch:
    """One batch of the workers' flat arrays (an empty one when no worker answered)."""
    if not parts:
        return Batch(**{f.name: None if f.name in ("state", "teacher_actions") else torch.zeros(0) for f in fields(Batch)})
    return Batch.concat([Batch.from_arrays(part) for part in parts])
