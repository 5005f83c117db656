"""One worker's envs: acting in them with a copy of the learner's network, a chunk at a time.

An :class:`EnvGroup` holds ``envs_per_worker`` envs and, at each chunk, the
learner's current weights (sent only when they changed) and those of any past
opponent in use. Every step it stacks the observations of every slot of all
its envs into one batch and runs one forward pass of the learner's network
(plus one per distinct past opponent in self-play), steps its envs and resets
finished ones. After ``trajectory_length`` steps it computes GAE over the
chunk, bootstrapping its end, and returns the learner's transitions. One
message per chunk instead of one per step matters: a pipe round trip costs
milliseconds on small virtual machines, as much as an engine step.

Episodes are seeded from (run seed, *boundary*, env, episode number), where a
boundary is the update at which envs last started fresh episodes; actions are
sampled with a generator seeded per chunk by the learner. So a run is a
function of its seed and its worker and env counts, and a run resumed from a
checkpoint sees the same experience as one that was never stopped.

Where a group runs is :mod:`marl.workers` (in the learner's process or a child
process) or :mod:`marl.ray_backend` (a Ray actor); :mod:`marl.collector`
gathers their chunks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from envs.styles import StyleGenerator
from marl.adapters import EpisodeSummary, SlotArrays, make_adapter
from marl.networks import StyleActorCritic
from marl.ppo import gae
from marl.style_sampling import lagging_style

SELF = "self"  # the learner plays every live slot (and learns from all of them)
_STYLE_STREAM = 0x57AB  # the style mixture's random stream, apart from the episode's own seed


def episode_seed(run_seed: int, boundary: int, env_index: int, episode: int, restart: int = 0) -> int:
    return int(np.random.SeedSequence([run_seed, boundary, env_index, episode, restart]).generate_state(1)[0])


@dataclass
class ChunkPart:
    """One worker's share of a chunk: flat transitions of the learner's slots and the episodes that ended."""

    arrays: dict[str, np.ndarray | None]
    episodes: list[tuple[str, EpisodeSummary]]
    opponents: list[str]
    pending: list[str]
    seconds: float = 0.0
    """The worker's wall time for the chunk, stepping and acting (the learner's wait is the slowest worker's)."""


class EnvGroup:
    """The envs of one worker, the networks that act in them, and the commands they answer.

    ``env_kwargs`` go to the envs, except four that are the worker's:
    ``env_version`` (which version of the scenario's env to build),
    ``teacher`` (true: label every step with the scenario's scripted teacher's
    action, for kickstarting; in 5v5 for both teams, so the learner's team_1 too),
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
        with_teacher = bool(env_kwargs.pop("teacher", False))
        self._style_weights: dict[str, float] | None = None
        self.adapters = [make_adapter(scenario, **env_kwargs) for _ in range(n_envs)]
        self.run_seed, self.env_offset = run_seed, env_offset
        probe = self.adapters[0]
        self.teachers: list | None = None
        if with_teacher:
            from marl.imitation import load_teacher, teacher_actions

            self._teacher_labels = teacher_actions
            self.teachers = [load_teacher(scenario) for _ in range(n_envs)]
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
        arrays = adapter.reset(seed, _mode_of(self.opponents[env]), styles)
        if self.teachers is not None:
            self.teachers[env].reset()
        return arrays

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
        started = time.perf_counter()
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
        teacher_actions = None if self.teachers is None else np.zeros(shape, dtype=np.int64)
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
                    if teacher_actions is not None:  # before the step: the teacher reads the state the policy saw
                        teacher_actions[t, env] = self._teacher_labels(self.teachers[env], adapter.env, S)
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
                  "state": None if state is None else flat(state),
                  "teacher_actions": None if teacher_actions is None else flat(teacher_actions)}
        return ChunkPart(arrays, episodes, list(self.opponents), list(self.pending), time.perf_counter() - started)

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
