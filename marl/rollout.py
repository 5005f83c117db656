"""Collecting experience: worker processes step envs, the learner acts for all of them at once.

Each step the learner stacks the observations of every slot of every env into
one batch and runs one forward pass of the learner's network (plus one per
distinct past opponent in self-play), then sends each worker its envs'
actions. Workers step their envs and reset finished episodes themselves. A
chunk is ``trajectory_length`` steps; GAE runs over it, bootstrapping the end.

Episodes are seeded from (run seed, *boundary*, env, episode number), where a
boundary is the update at which envs last started fresh episodes (the trainer
does so at every checkpoint interval), so a run resumed from a checkpoint sees
the same experience as one that was never stopped.

A worker that dies or does not answer within ``step_timeout_s`` is replaced by
a new process with fresh episodes; the transitions its envs gave in the
current chunk are dropped, with a warning, and training goes on.
"""

from __future__ import annotations

import multiprocessing as mp
import warnings
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import torch

from marl.adapters import EpisodeSummary, SlotArrays, StepResult, make_adapter
from marl.networks import StyleActorCritic
from marl.ppo import Batch, gae

SELF = "self"  # the learner plays every live slot (and learns from all of them)


class WorkerFailure(RuntimeError):
    """A worker died, hung, or raised while stepping."""


def episode_seed(run_seed: int, boundary: int, env_index: int, episode: int, restart: int = 0) -> int:
    return int(np.random.SeedSequence([run_seed, boundary, env_index, episode, restart]).generate_state(1)[0])


class EnvGroup:
    """The envs of one worker and the commands they answer."""

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict) -> None:
        self.adapters = [make_adapter(scenario, **env_kwargs) for _ in range(n_envs)]

    def reset(self, seeds: list[int], modes: list[str]) -> list[SlotArrays]:
        return [adapter.reset(seed, mode) for adapter, seed, mode in zip(self.adapters, seeds, modes)]

    def step(self, actions: np.ndarray, next_seeds: list[int], next_modes: list[str]) -> list[tuple[StepResult, SlotArrays | None]]:
        out = []
        for adapter, action, seed, mode in zip(self.adapters, actions, next_seeds, next_modes):
            result = adapter.step(action)
            fresh = adapter.reset(seed, mode) if result.done else None
            out.append((result, fresh))
        return out

    def close(self) -> None:
        for adapter in self.adapters:
            adapter.close()


def _worker_main(conn, scenario: str, n_envs: int, env_kwargs: dict) -> None:
    torch.set_num_threads(1)
    group = EnvGroup(scenario, n_envs, env_kwargs)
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

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict) -> None:
        self.group = EnvGroup(scenario, n_envs, env_kwargs)
        self.pid = None

    def send(self, command: str, *payload) -> None:
        self._answer = getattr(self.group, command)(*payload)

    def receive(self, timeout: float | None = None):
        return self._answer

    def request(self, command: str, *payload, timeout: float | None = None):
        self.send(command, *payload)
        return self.receive(timeout)

    def close(self) -> None:
        self.group.close()


class ProcessWorker:
    """Envs stepped in a child process, answering over a pipe."""

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict, start_timeout: float = 120.0) -> None:
        context = mp.get_context("spawn")
        self._conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, scenario, n_envs, env_kwargs), daemon=True)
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

    def close(self) -> None:
        try:
            self._conn.send(("close", ()))
        except (BrokenPipeError, ConnectionError, OSError):
            pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=5)
        self._conn.close()


@dataclass
class Chunk:
    """One chunk of transitions of the learner's slots, flattened, plus the episodes that ended in it."""

    batch: Batch
    episodes: list[tuple[str, EpisodeSummary]] = field(default_factory=list)  # (opponent name, summary)
    agent_steps: int = 0
    dropped: int = 0


def _stack(arrays: list[SlotArrays]) -> dict[str, np.ndarray]:
    out = {name: np.stack([getattr(a, name) for a in arrays]) for name in ("obs", "style", "mask", "live")}
    out["state"] = None if arrays[0].state is None else np.stack([a.state for a in arrays])
    return out


class Collector:
    """Runs the workers and turns their steps into chunks for PPO."""

    def __init__(self, scenario: str, num_workers: int, envs_per_worker: int, seed: int,
                 env_kwargs: dict | None = None, step_timeout_s: float = 60.0,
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
        self.workers = [self._spawn() for _ in range(self._n_workers)]
        probe = make_adapter(scenario, **self.env_kwargs) if not self._local else self.workers[0].group.adapters[0]
        self.n_slots, self.obs_dim, self.style_dim = probe.n_slots, probe.obs_dim, probe.style_dim
        self.n_actions, self.n_ids, self.state_dim = probe.n_actions, probe.n_ids, probe.state_dim
        self.slot_ids, self.slot_team = probe.slot_ids.copy(), probe.slot_team.copy()
        if not self._local:
            probe.close()
        self.boundary = 0
        self._episode = np.zeros(self.num_envs, dtype=np.int64)
        self._restarts = 0
        self._current: list[SlotArrays] = []
        self.opponents: list[str] = [SELF] * self.num_envs  # who plays team_1 in each env's current episode
        self._pending: list[str] = [SELF] * self.num_envs  # ... and in its next one

    def _spawn(self):
        if self._local:
            return LocalWorker(self.scenario, self.envs_per_worker, self.env_kwargs)
        if self.backend == "ray":
            from marl.ray_backend import RayWorker

            return RayWorker(self.scenario, self.envs_per_worker, self.env_kwargs)
        return ProcessWorker(self.scenario, self.envs_per_worker, self.env_kwargs)

    def _envs_of(self, worker: int) -> range:
        return range(worker * self.envs_per_worker, (worker + 1) * self.envs_per_worker)

    def _seed(self, env: int) -> int:
        return episode_seed(self.seed, self.boundary, env, int(self._episode[env]), self._restarts)

    @staticmethod
    def mode_of(opponent: str) -> str:
        return opponent if opponent.startswith("builtin") else "agents"

    def start(self, boundary: int, opponents: list[str], pending: list[str]) -> None:
        """Start fresh episodes in every env (at a checkpoint boundary)."""
        self.boundary = boundary
        self._episode[:] = 0
        self.opponents, self._pending = list(opponents), list(pending)
        self._current = [None] * self.num_envs
        for worker in range(self._n_workers):
            self._reset_worker(worker)

    def _reset_worker(self, worker: int) -> None:
        envs = self._envs_of(worker)
        seeds = [self._seed(e) for e in envs]
        modes = [self.mode_of(self.opponents[e]) for e in envs]
        for env, arrays in zip(envs, self.workers[worker].request("reset", seeds, modes, timeout=self.step_timeout_s)):
            self._current[env] = arrays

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
            self.workers[worker] = self._spawn()
        self._reset_worker(worker)

    def collect(self, net: StyleActorCritic, length: int, gamma: float, lam: float, generator: torch.Generator,
                opponent_nets: dict[str, StyleActorCritic], next_opponent: Callable[[], str]) -> Chunk:
        """``length`` steps of every env; ``next_opponent()`` draws the opponent of each new episode."""
        E, S = self.num_envs, self.n_slots
        shape = (length, E, S)
        obs = np.zeros(shape + (self.obs_dim,), dtype=np.float32)
        style = np.zeros(shape + (self.style_dim,), dtype=np.float32)
        mask = np.zeros(shape + (self.n_actions,), dtype=bool)
        state = np.zeros(shape + (self.state_dim,), dtype=np.float32) if self.state_dim else None
        actions = np.zeros(shape, dtype=np.int64)
        log_probs = np.zeros(shape, dtype=np.float32)
        values = np.zeros(shape, dtype=np.float32)
        rewards = np.zeros(shape, dtype=np.float32)
        dones = np.zeros(shape, dtype=bool)
        learn = np.zeros(shape, dtype=bool)
        dropped_envs: set[int] = set()
        chunk = Chunk(batch=None)
        ids = np.broadcast_to(self.slot_ids, (E, S))

        for t in range(length):
            current = _stack(self._current)
            owner = self._owners()  # (E, S): "" = learner, else the opponent net's name; live decides who acts
            live = current["live"]
            obs[t], style[t], mask[t] = current["obs"], current["style"], current["mask"]
            if state is not None:
                state[t] = current["state"]
            learn[t] = live & (owner == "")
            step_actions = np.zeros((E, S), dtype=np.int64)
            for name, rows in self._groups(owner, live).items():
                model = net if name == "" else opponent_nets[name]
                a, lp, v = model.act(*self._tensors(current, ids, rows), generator=generator)
                step_actions[rows] = a.numpy()
                if name == "":
                    log_probs[t][rows], values[t][rows] = lp.numpy(), v.numpy()
            actions[t] = step_actions
            results = self._step_all(step_actions, dropped_envs)
            for env, (result, fresh) in results.items():
                rewards[t, env] = result.rewards
                dones[t, env] = result.done
                if result.truncated and result.final is not None:
                    final = _stack([result.final])
                    rows = np.zeros((1, S), dtype=bool)
                    rows[0] = learn[t, env]
                    if rows.any():
                        _, _, v_final = net.act(*self._tensors(final, ids[:1], rows), generator=generator)
                        rewards[t, env][rows[0]] += gamma * v_final.numpy()
                if result.summary is not None:
                    chunk.episodes.append((self.opponents[env], result.summary))
                if result.done:
                    self._episode[env] += 1
                    self.opponents[env] = self._pending[env]
                    self._pending[env] = next_opponent()
                    self._current[env] = fresh
                else:
                    self._current[env] = result.arrays

        current = _stack(self._current)
        last_values = np.zeros((E, S), dtype=np.float32)
        rows = current["live"] & (self._owners() == "")
        if rows.any():
            _, _, v = net.act(*self._tensors(current, ids, rows), generator=generator)
            last_values[rows] = v.numpy()
        for env in dropped_envs:
            learn[:, env] = False
        advantages, returns = gae(rewards.reshape(length, -1), values.reshape(length, -1),
                                  dones.reshape(length, -1), last_values.reshape(-1),
                                  gamma, lam)
        keep = learn.reshape(-1)
        flat = lambda x: torch.as_tensor(x.reshape((-1,) + x.shape[3:])[keep])  # noqa: E731
        chunk.batch = Batch(
            obs=flat(obs), style=flat(style), mask=flat(mask), agent_ids=flat(np.broadcast_to(ids, shape)),
            actions=flat(actions), old_log_probs=flat(log_probs), old_values=flat(values),
            advantages=torch.as_tensor(advantages.reshape(-1)[keep]), returns=torch.as_tensor(returns.reshape(-1)[keep]),
            state=None if state is None else flat(state),
        )
        chunk.agent_steps = int(keep.sum())
        chunk.dropped = len(dropped_envs)
        return chunk

    def _owners(self) -> np.ndarray:
        """(E, S) who acts in each slot: "" for the learner, else an opponent net's name."""
        owner = np.full((self.num_envs, self.n_slots), "", dtype=object)
        for env, opponent in enumerate(self.opponents):
            if opponent != SELF and not opponent.startswith("builtin"):
                owner[env, self.slot_team == 1] = opponent
        return owner

    @staticmethod
    def _groups(owner: np.ndarray, live: np.ndarray) -> dict[str, np.ndarray]:
        groups = {}
        for name in sorted(set(owner[live].tolist())):
            groups[name] = live & (owner == name)
        return groups

    def _tensors(self, current: dict, ids: np.ndarray, rows: np.ndarray):
        state = None if current["state"] is None else torch.as_tensor(current["state"][rows])
        return (torch.as_tensor(current["obs"][rows]), torch.as_tensor(current["style"][rows]),
                torch.as_tensor(current["mask"][rows]), torch.as_tensor(ids[rows]), state)

    def _step_all(self, actions: np.ndarray, dropped: set[int]) -> dict[int, tuple[StepResult, SlotArrays | None]]:
        """Send every worker its actions first, then gather the answers: the workers step in parallel."""
        failed: dict[int, Exception] = {}
        for worker in range(self._n_workers):
            envs = list(self._envs_of(worker))
            # The seed and opponent of the episode that starts if the current one ends now.
            seeds = [episode_seed(self.seed, self.boundary, env, int(self._episode[env]) + 1, self._restarts)
                     for env in envs]
            modes = [self.mode_of(self._pending[env]) for env in envs]
            try:
                self.workers[worker].send("step", actions[envs], seeds, modes)
            except WorkerFailure as error:
                failed[worker] = error
        results = {}
        for worker in range(self._n_workers):
            envs = list(self._envs_of(worker))
            if worker not in failed:
                try:
                    results.update(zip(envs, self.workers[worker].receive(self.step_timeout_s)))
                    continue
                except WorkerFailure as error:
                    failed[worker] = error
            dropped.update(envs)
        for worker, error in failed.items():
            self._restart(worker, error)
        return results

    def close(self) -> None:
        for worker in self.workers:
            worker.close()
