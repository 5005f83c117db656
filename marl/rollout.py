"""Collecting experience: each worker acts for its own envs with a copy of the learner's network.

A worker holds ``envs_per_worker`` envs and, at each chunk, the learner's
current weights (sent only when they changed) and those of any past opponent
in use. Every step it stacks the observations of every slot of all its envs
into one batch and runs one forward pass of the learner's network (plus one
per distinct past opponent in self-play), steps its envs and resets finished
ones. After ``trajectory_length`` steps it computes GAE over the chunk,
bootstrapping its end, and sends the learner's transitions back. One message
per chunk instead of one per step matters: a pipe round trip costs
milliseconds on small virtual machines, as much as an engine step.

Episodes are seeded from (run seed, *boundary*, env, episode number), where a
boundary is the update at which envs last started fresh episodes (the trainer
does so at every checkpoint interval); actions are sampled with a generator
seeded per chunk by the learner. So a run is a function of its seed and its
worker and env counts, and a run resumed from a checkpoint sees the same
experience as one that was never stopped.

A worker that dies, or takes more than ``step_timeout_s`` per step of a chunk, is replaced by
a new process with fresh episodes; its chunk is dropped, with a warning, and
training goes on.
"""

from __future__ import annotations

import multiprocessing as mp
import warnings
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
import torch

from envs.styles import StyleGenerator
from marl.adapters import EpisodeSummary, SlotArrays, make_adapter
from marl.networks import StyleActorCritic
from marl.ppo import Batch, gae
from marl.style_sampling import lagging_style

SELF = "self"  # the learner plays every live slot (and learns from all of them)
_STYLE_STREAM = 0x57AB  # the style mixture's random stream, apart from the episode's own seed


class WorkerFailure(RuntimeError):
    """A worker died, hung, or raised while stepping."""


def episode_seed(run_seed: int, boundary: int, env_index: int, episode: int, restart: int = 0) -> int:
    return int(np.random.SeedSequence([run_seed, boundary, env_index, episode, restart]).generate_state(1)[0])


@dataclass
class ChunkPart:
    """One worker's share of a chunk: flat transitions of the learner's slots and the episodes that ended."""

    arrays: dict[str, np.ndarray | None]
    episodes: list[tuple[str, EpisodeSummary]]
    opponents: list[str]
    pending: list[str]


class EnvGroup:
    """The envs of one worker, the networks that act in them, and the commands they answer.

    ``env_kwargs`` go to the envs, except three that are the worker's:
    ``env_version`` (which version of the scenario's env to build),
    ``style_eval_share`` (the share of new episodes whose style the worker draws
    evaluation-like, :meth:`envs.styles.StyleGenerator.sample_eval_like`) and
    ``style_adaptive_share`` (the share drawn by the learner's lag weights,
    :func:`marl.style_sampling.lagging_style`); the others keep the env's own
    uniform draw.
    """

    def __init__(self, scenario: str, n_envs: int, env_kwargs: dict, run_seed: int = 0, env_offset: int = 0) -> None:
        env_kwargs = dict(env_kwargs)
        self.eval_share = float(env_kwargs.pop("style_eval_share", 0.0))
        self.adaptive_share = float(env_kwargs.pop("style_adaptive_share", 0.0))
        self._style_weights: dict[str, float] | None = None
        self.adapters = [make_adapter(scenario, **env_kwargs) for _ in range(n_envs)]
        self.run_seed, self.env_offset = run_seed, env_offset
        probe = self.adapters[0]
        self.term_names = tuple(probe.term_names)
        self.n_slots, self.slot_ids, self.slot_team = probe.n_slots, probe.slot_ids, probe.slot_team
        self._net: StyleActorCritic | None = None
        self._version = -1
        self._opponent_nets: dict[str, StyleActorCritic] = {}

    def describe(self) -> dict:
        a = self.adapters[0]
        return {"n_slots": a.n_slots, "obs_dim": a.obs_dim, "style_dim": a.style_dim, "n_actions": a.n_actions,
                "n_ids": a.n_ids, "state_dim": a.state_dim, "slot_ids": a.slot_ids, "slot_team": a.slot_team,
                "term_names": list(a.term_names)}

    # ------------------------------------------------------------ episodes
    def _seed(self, env: int) -> int:
        return episode_seed(self.run_seed, self.boundary, self.env_offset + env, int(self._episode[env]), self._restarts)

    def _reset(self, env: int) -> SlotArrays:
        seed = self._seed(env)
        adapter = self.adapters[env]
        styles = None
        if self.eval_share > 0.0 or self.adaptive_share > 0.0:
            rng = np.random.default_rng([seed, _STYLE_STREAM])
            draw = rng.random()
            generator = StyleGenerator(adapter.spec, seed=rng)
            if draw < self.eval_share:
                styles = {team: generator.sample_eval_like() for team in adapter.teams}
            elif draw < self.eval_share + self.adaptive_share and self._style_weights:
                styles = {team: lagging_style(adapter.spec, generator, self._style_weights) for team in adapter.teams}
        return adapter.reset(seed, _mode_of(self.opponents[env]), styles)

    def start(self, boundary: int, restarts: int, opponents: list[str], pending: list[str]) -> None:
        """Fresh episodes in every env."""
        self.boundary, self._restarts = boundary, restarts
        self._episode = np.zeros(len(self.adapters), dtype=np.int64)
        self.opponents, self.pending = list(opponents), list(pending)
        self._current = [self._reset(e) for e in range(len(self.adapters))]

    # ------------------------------------------------------------ networks
    def _load(self, meta: dict, version: int, weights: dict | None, opponents: dict[str, dict]) -> None:
        from marl.checkpoint import build_network

        if self._net is None:
            self._net = build_network(meta).eval()
        if weights is not None and version != self._version:
            self._net.load_state_dict(weights)
            self._version = version
        for name, state in opponents.items():  # None: the worker has these weights already
            if state is not None:
                net = build_network(meta).eval()
                net.load_state_dict(state)
                self._opponent_nets[name] = net
            elif name not in self._opponent_nets:
                raise RuntimeError(f"opponent {name!r} was never sent to this worker")
        in_use = set(self.opponents) | set(self.pending)  # an evicted snapshot may still be playing
        for name in list(self._opponent_nets):
            if name not in opponents and name not in in_use:
                del self._opponent_nets[name]

    def _owners(self) -> np.ndarray:
        owner = np.full((len(self.adapters), self.n_slots), "", dtype=object)
        for env, opponent in enumerate(self.opponents):
            if opponent != SELF and not opponent.startswith("builtin"):
                owner[env, self.slot_team == 1] = opponent
        return owner

    def _act(self, current: dict, owner: np.ndarray, ids: np.ndarray, generator: torch.Generator,
             out: tuple | None = None) -> np.ndarray:
        """One forward pass per network over every live slot it plays; fills (log_probs, values) for the learner."""
        live = current["live"]
        actions = np.zeros(live.shape, dtype=np.int64)
        for name in sorted(set(owner[live].tolist())):
            rows = live & (owner == name)
            net = self._net if name == "" else self._opponent_nets[name]
            a, lp, v = net.act(*_tensors(current, ids, rows), generator=generator)
            actions[rows] = a.numpy()
            if name == "" and out is not None:
                out[0][rows], out[1][rows] = lp.numpy(), v.numpy()
        return actions

    # ------------------------------------------------------------ collection
    def collect(self, meta: dict, version: int, weights: dict | None, opponent_weights: dict[str, dict],
                length: int, gamma: float, lam: float, sample_seed: int, upcoming: list[list[str]],
                style_weights: dict[str, float] | None = None) -> ChunkPart:
        """``length`` steps of every env; ``upcoming[e]`` are the opponents of env e's next new episodes, in order.

        ``style_weights``: the learner's lag weights for the adaptive share of new episodes' styles.
        """
        self._load(meta, version, weights, opponent_weights)
        self._style_weights = style_weights
        generator = torch.Generator().manual_seed(sample_seed)
        upcoming = [list(queue) for queue in upcoming]
        E, S = len(self.adapters), self.n_slots
        per_term = meta.get("value_terms") is not None
        K = len(meta["value_terms"]) if per_term else 1
        ids = np.broadcast_to(self.slot_ids, (E, S))
        first = self._current[0]
        shape = (length, E, S)
        obs = np.zeros(shape + first.obs.shape[1:], dtype=np.float32)
        style = np.zeros(shape + first.style.shape[1:], dtype=np.float32)
        mask = np.zeros(shape + first.mask.shape[1:], dtype=bool)
        state = None if first.state is None else np.zeros(shape + first.state.shape[1:], dtype=np.float32)
        actions = np.zeros(shape, dtype=np.int64)
        log_probs = np.zeros(shape, dtype=np.float32)
        values = np.zeros(shape + (K,), dtype=np.float32)
        rewards = np.zeros(shape + (K,), dtype=np.float32)
        dones = np.zeros(shape, dtype=bool)
        learn = np.zeros(shape, dtype=bool)
        episodes: list[tuple[str, EpisodeSummary]] = []
        with torch.no_grad():
            for t in range(length):
                current = _stack(self._current)
                owner = self._owners()
                obs[t], style[t], mask[t] = current["obs"], current["style"], current["mask"]
                if state is not None:
                    state[t] = current["state"]
                learn[t] = current["live"] & (owner == "")
                actions[t] = self._act(current, owner, ids, generator, (log_probs[t], values[t]))
                for env, adapter in enumerate(self.adapters):
                    result = adapter.step(actions[t, env])
                    rewards[t, env] = result.term_rewards if per_term else result.rewards[:, None]
                    dones[t, env] = result.done
                    if result.truncated and result.final is not None and learn[t, env].any():
                        # A time-limit cut is not a terminal state: bootstrap from the final observation.
                        final = _stack([result.final])
                        rows = learn[t, env][None, :]
                        _, _, v_final = self._net.act(*_tensors(final, ids[:1], rows), generator=generator)
                        rewards[t, env][rows[0]] += gamma * v_final.numpy()
                    if result.summary is not None:
                        episodes.append((self.opponents[env], result.summary))
                    if result.done:
                        self._episode[env] += 1
                        self.opponents[env] = self.pending[env]
                        self.pending[env] = upcoming[env].pop(0) if upcoming[env] else SELF
                        self._current[env] = self._reset(env)
                    else:
                        self._current[env] = result.arrays
            current = _stack(self._current)
            last_values = np.zeros((E, S, K), dtype=np.float32)
            rows = current["live"] & (self._owners() == "")
            if rows.any():
                _, _, v = self._net.act(*_tensors(current, ids, rows), generator=generator)
                last_values[rows] = v.numpy()
        # Each term is a reward stream of its own: GAE runs over (env, slot, term) columns alike.
        term_dones = np.repeat(dones[..., None], K, axis=-1)
        advantages, returns = gae(rewards.reshape(length, -1), values.reshape(length, -1),
                                  term_dones.reshape(length, -1), last_values.reshape(-1), gamma, lam)
        keep = learn.reshape(-1)

        def flat(x):
            return x.reshape((-1,) + x.shape[3:])[keep]

        arrays = {"obs": flat(obs), "style": flat(style), "mask": flat(mask), "agent_ids": flat(np.broadcast_to(ids, shape)),
                  "actions": flat(actions), "old_log_probs": flat(log_probs), "old_values": flat(values),
                  "advantages": advantages.reshape(-1, K)[keep], "returns": returns.reshape(-1, K)[keep],
                  "state": None if state is None else flat(state)}
        return ChunkPart(arrays, episodes, list(self.opponents), list(self.pending))

    def close(self) -> None:
        for adapter in self.adapters:
            adapter.close()


def _mode_of(opponent: str) -> str:
    return opponent if opponent.startswith("builtin") else "agents"


def _stack(arrays: list[SlotArrays]) -> dict[str, np.ndarray]:
    out = {name: np.stack([getattr(a, name) for a in arrays]) for name in ("obs", "style", "mask", "live")}
    out["state"] = None if arrays[0].state is None else np.stack([a.state for a in arrays])
    return out


def _tensors(current: dict, ids: np.ndarray, rows: np.ndarray):
    state = None if current["state"] is None else torch.as_tensor(current["state"][rows])
    return (torch.as_tensor(current["obs"][rows]), torch.as_tensor(current["style"][rows]),
            torch.as_tensor(current["mask"][rows]), torch.as_tensor(ids[rows]), state)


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

    def close(self) -> None:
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
        """
        from marl.checkpoint import network_meta

        meta = network_meta(net, self.scenario, net.config, self.state_dim, self.env_version)
        upcoming = [[next_opponent() for _ in range(2)] for _ in range(self.num_envs)]
        weights = net.state_dict()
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
        parts: list[ChunkPart] = []
        for worker in range(self._n_workers):
            if worker in failed:
                continue
            try:
                part = self.workers[worker].receive(self.step_timeout_s * length)
            except WorkerFailure as error:
                failed[worker] = error
                continue
            self._sent_version[worker] = version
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
        return chunk

    def _evicted(self, snapshots: Mapping[str, dict]) -> set[str]:
        return {name for name in self.opponents + self.pending
                if name != SELF and not name.startswith("builtin") and name not in snapshots}

    def close(self) -> None:
        for worker in self.workers:
            worker.close()


def _batch_of(parts: list[dict]) -> Batch:
    """One batch of the workers' flat arrays (an empty one when no worker answered)."""
    names = ("obs", "style", "mask", "agent_ids", "actions", "old_log_probs", "old_values", "advantages", "returns",
             "state")
    values = {}
    for name in names:
        if not parts or parts[0][name] is None:
            values[name] = None if name == "state" else torch.zeros(0)
        else:
            values[name] = torch.as_tensor(np.concatenate([p[name] for p in parts]))
    return Batch(**values)
