"""Imitation of a scripted teacher (DAgger), to start a style-conditioned policy before PPO.

PPO alone has not taught the highway policy to overtake, which Speed = 1 needs
among highway-v0's traffic (docs/training.md). A scripted driver that follows
every style by rule (:class:`envs.highway.driver.StyleDriver`) can: this module
copies it into the policy network, and ``lcmsp train --init_from`` then trains
that network on the style rewards as usual. The single-player football drill
has one too (:class:`envs.football.teacher.StylePlayer`), which navigates as the
asked area and move type say.

DAgger (Ross, Gordon and Bagnell, AISTATS 2011): round 0 lets the teacher
drive; in round ``i`` each step's action is the teacher's with probability
``beta ** i`` and else the policy's own (sampled, or its most likely with
``acting="greedy"``, the way the copy will then be played), and every visited state is
labelled with the teacher's action. The policy trains on all the rounds' states
(cross-entropy on the teacher's actions), so it learns to recover from the states
its own mistakes lead to, which copying the teacher's drives alone never shows it.
The critic trains beside it on the discounted return of each reward term along
the drives (per term for a per-term critic), so that PPO starts with values
that fit the policy it starts from.

The teacher is the scenario's (:attr:`envs.scenarios.Scenario.teacher`); it reads
the env's state, which the policy does not see. The network is the one
``lcmsp train`` builds from the same :class:`~marl.config.TrainConfig`, so the
written ``policy.pt`` is what ``--init_from`` and the evaluation commands load.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import time
import typing
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import torch

from envs.scenarios import get_scenario
from envs.styles import StyleGenerator
from marl.adapters import make_adapter
from marl.checkpoint import POLICY, check_acting, network_meta, save_policy, warm_start
from marl.config import TrainConfig
from marl.networks import StyleActorCritic
from marl.ppo import action_share_weights

LOG = "imitation.jsonl"
"""One line per DAgger round in the run folder."""


@dataclass
class ImitationConfig:
    """The DAgger schedule and the supervised updates."""

    rounds: int = 6
    """DAgger rounds; round 0 is the teacher's own drives."""
    episodes: int = 40
    """Episodes per round."""
    beta: float = 0.5
    """In round i the teacher acts with probability beta ** i, else the policy does."""
    epochs: int = 4
    """Passes over all the rounds' states after each round."""
    batch_size: int = 512
    learning_rate: float = 1e-3
    value_coef: float = 0.5
    """Weight of the critic's loss beside the policy's cross-entropy."""
    opponent: str = "agents"
    """5v5: ``agents`` (the teacher, or the policy, plays both teams, each with its own style) or
    ``builtin:<difficulty>`` (team_0 against gfootball's AI at that difficulty). The other scenarios always
    play the built-in AI (or none) and take ``agents``."""
    balance: float = 0.0
    """Each teacher action's states weighted by its share of all the labels to the power -balance: 0 the plain
    cross-entropy, 1 every action alike (a driver's rare brakes and escapes count more)."""
    acting: str = "sample"
    """How the copy is played (``marl.checkpoint.ACTING``), written into its policy file: ``greedy`` copies act on
    their most likely action, and in the DAgger rounds the policy's own steps are then greedy too, so the states
    labelled are the ones it will visit when played."""

    def validate(self) -> None:
        if self.rounds < 1 or self.episodes < 1 or self.epochs < 1 or self.batch_size < 1:
            raise ValueError("rounds, episodes, epochs and batch_size must be at least 1")
        if not 0.0 <= self.beta <= 1.0:
            raise ValueError(f"beta must lie in [0, 1], got {self.beta}")
        if self.learning_rate <= 0 or self.value_coef < 0:
            raise ValueError("learning_rate must be positive and value_coef at least 0")
        if not 0.0 <= self.balance <= 1.0:
            raise ValueError(f"balance must lie in [0, 1], got {self.balance}")
        check_acting(self.acting, "--acting")
        if self.opponent != "agents":
            kind, _, difficulty = self.opponent.partition(":")
            try:
                level = float(difficulty)
            except ValueError:
                level = -1.0
            if kind != "builtin" or not 0.0 <= level <= 1.0:
                raise ValueError(f"opponent must be 'agents' or 'builtin:<difficulty in [0, 1]>', got {self.opponent!r}")


TEACHER_SETTINGS_ENV = "LCMSP_TEACHER_SETTINGS"
"""A JSON object of the teacher's settings to change (``{"pass_pressure": 0.25}``; a nested settings object as an
object), read by :func:`load_teacher` in every process, so that ``lcmsp imitate`` and ``lcmsp evaluate --policy
teacher`` (with its workers) play a variant of the teacher without a code change."""


def load_teacher(scenario: str, settings: Mapping[str, Any] | None = None) -> Any:
    """A new instance of the scenario's teacher; a ValueError names the scenarios that have one.

    ``settings`` (default: the JSON in ``$LCMSP_TEACHER_SETTINGS``) changes fields of the teacher's settings
    dataclass (its constructor's ``settings``); an unknown field is a ValueError listing the known ones."""
    path = get_scenario(scenario).teacher
    if path is None:
        from envs.scenarios import scenario_names

        have = [name for name in scenario_names() if get_scenario(name).teacher is not None]
        raise ValueError(f"{scenario} has no scripted teacher to imitate; scenarios with one: {', '.join(have)}")
    module, _, name = path.partition(":")
    cls = getattr(importlib.import_module(module), name)
    if settings is None:
        settings = teacher_settings_from_env()
    return cls(_settings_of(cls, settings)) if settings else cls()


def teacher_settings_from_env() -> dict[str, Any]:
    """``$LCMSP_TEACHER_SETTINGS`` as a dict ({} when unset); bad JSON is a ValueError naming the variable."""
    text = os.environ.get(TEACHER_SETTINGS_ENV, "").strip()
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{TEACHER_SETTINGS_ENV} is not JSON ({error.msg}); give an object such as "
                         '\'{"pass_pressure": 0.25}\'') from None
    if not isinstance(value, dict):
        raise ValueError(f"{TEACHER_SETTINGS_ENV} must be a JSON object of settings, got {text!r}")
    return value


def _settings_of(cls: type, overrides: Mapping[str, Any]) -> Any:
    """``cls``'s settings dataclass with ``overrides`` applied (lists to tuples, objects to nested settings)."""
    kind = _dataclass_in(typing.get_type_hints(cls.__init__).get("settings"))
    if kind is None:
        raise ValueError(f"{cls.__name__} takes no settings")
    return _dataclass_with(kind, overrides)


def _dataclass_in(hint: Any) -> type | None:
    """The dataclass a type hint names (``X`` or ``X | None``), if any."""
    return next((t for t in typing.get_args(hint) or (hint,) if dataclasses.is_dataclass(t)), None)


def _dataclass_with(kind: type, overrides: Mapping[str, Any], base: Any = None) -> Any:
    """``base`` (default: ``kind()``) with ``overrides``; a nested settings object starts from the field's default."""
    base = kind() if base is None else base
    known = {f.name: f for f in dataclasses.fields(kind)}
    unknown = sorted(set(overrides) - set(known))
    if unknown:
        raise ValueError(f"{kind.__name__} has no setting {', '.join(unknown)}; its settings: {', '.join(known)}")
    hints = typing.get_type_hints(kind)
    values = {}
    for key, value in overrides.items():
        nested = _dataclass_in(hints[key])
        if nested is not None and isinstance(value, Mapping):
            current = getattr(base, key)
            value = _dataclass_with(nested, value, current if dataclasses.is_dataclass(current) else None)
        elif isinstance(value, list):
            value = tuple(value)
        values[key] = value
    return dataclasses.replace(base, **values)


def teacher_actions(teacher: Any, env: Any, n_slots: int) -> np.ndarray:
    """The teacher's action for each of the ``n_slots`` slots, in the env's agent order: a one-agent teacher's
    ``act`` returns an action, a team's (:class:`envs.football.teacher.TeamStylePlayer`) one per agent. A 5v5
    env against the built-in AI has only team_0's agents, the first slots: the others get idle (no agent acts
    in them)."""
    actions = np.atleast_1d(np.asarray(teacher.act(env), dtype=np.int64))
    agents = len(getattr(getattr(env, "inner", env), "possible_agents", ())) or n_slots
    if actions.shape != (min(agents, n_slots),):
        raise ValueError(f"the teacher gave {actions.size} actions for {min(agents, n_slots)} agents")
    return np.concatenate([actions, np.zeros(n_slots - actions.size, dtype=np.int64)])


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """Per-step discounted returns of one episode's (T, K) rewards, not bootstrapped past its end."""
    out = np.zeros_like(rewards, dtype=np.float64)
    running = np.zeros(rewards.shape[1:], dtype=np.float64)
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out.astype(np.float32)


class Imitation:
    """DAgger; see the module docstring. In 5v5 self-play (``opponent`` ``agents``) both teams' agents are
    labelled and learned, as PPO learns them."""

    def __init__(self, config: TrainConfig, run_dir: str | Path, imitation: ImitationConfig | None = None,
                 env_kwargs: dict | None = None, teacher_factory: Callable[[], Any] | None = None) -> None:
        config.validate()
        self.config, self.imitation = config, imitation or ImitationConfig()
        self.imitation.validate()
        self.run_dir = Path(run_dir)
        if (self.run_dir / POLICY).exists():
            raise ValueError(f"{self.run_dir} already holds a policy ({POLICY}); give another --run-dir")
        torch.set_num_threads(config.torch_threads)
        self.teacher = (teacher_factory or (lambda: load_teacher(config.scenario)))()
        self.adapter = make_adapter(config.scenario, config.env_version, **{**config.road_kwargs(), **(env_kwargs or {})})
        if self.imitation.opponent != "agents" and not get_scenario(config.scenario).self_play:
            raise ValueError(f"{config.scenario} always plays the built-in AI; give --opponent agents (the default)")
        self.team = get_scenario(config.scenario).learner_team
        a = self.adapter
        torch.manual_seed(config.seed)
        self.net = StyleActorCritic(a.obs_dim, a.style_dim, a.n_actions, a.n_ids, a.state_dim, config.network,
                                    a.term_names if config.critic.per_term else None)
        if config.init_from:
            # From a trained policy (lcmsp train's or an earlier imitation's): DAgger then corrects its choices.
            warm_start(self.net, config.init_from, config.scenario)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=self.imitation.learning_rate)
        self.rng = np.random.default_rng(config.seed)
        self.generator = torch.Generator().manual_seed(config.seed)
        self._centralized = a.state_dim is not None  # the critic reads the global state (football)
        self._data: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "style", "mask", "state", "ids", "action",
                                                                    "returns")}
        self.history: list[dict] = []

    # ------------------------------------------------------------ collection
    def _episode(self, teacher_share: float, seed: int) -> dict[str, Any]:
        a = self.adapter
        styles = None
        if self.rng.random() < self.config.styles.eval_share:
            styles = {self.team: StyleGenerator(a.spec, seed=int(self.rng.integers(2**31))).sample_eval_like()}
        arrays = a.reset(seed, self.imitation.opponent, styles)
        self.teacher.reset()
        keys = ("obs", "style", "mask", "state", "action", "rewards")
        rows: list[dict[str, list]] = [{k: [] for k in keys} for _ in range(a.n_slots)]  # per agent, its live steps
        agree = labelled = 0
        while True:
            labels = teacher_actions(self.teacher, a.env, a.n_slots)
            with torch.no_grad():
                state = torch.as_tensor(arrays.state) if self._centralized else None
                own, _, _ = self.net.act(torch.as_tensor(arrays.obs), torch.as_tensor(arrays.style),
                                         torch.as_tensor(arrays.mask), torch.as_tensor(a.slot_ids), state,
                                         generator=self.generator, deterministic=self.imitation.acting == "greedy")
            own = own.numpy()
            actions = np.where(self.rng.random(a.n_slots) < teacher_share, labels, own)
            live = np.flatnonzero(arrays.live)
            for slot in live:
                r = rows[slot]
                r["obs"].append(arrays.obs[slot])
                r["style"].append(arrays.style[slot])
                r["mask"].append(arrays.mask[slot])
                if self._centralized:
                    r["state"].append(arrays.state[slot])
                r["action"].append(int(labels[slot]))
            agree += int((own[live] == labels[live]).sum())
            labelled += len(live)
            result = a.step(actions)
            for slot in live:
                rows[slot]["rewards"].append(result.term_rewards[slot] if self.config.critic.per_term
                                             else result.rewards[slot:slot + 1])  # (K,) or the scalar critic's (1,)
            arrays = result.arrays
            if result.done:
                break
        steps = total = 0
        for slot, r in enumerate(rows):
            if not r["action"]:
                continue
            rewards = np.asarray(r["rewards"], dtype=np.float32)
            for key in ("obs", "style", "mask", "action") + (("state",) if self._centralized else ()):
                self._data[key].append(np.asarray(r[key]))
            self._data["ids"].append(np.full(len(r["action"]), a.slot_ids[slot], dtype=np.int64))
            self._data["returns"].append(discounted_returns(rewards, self.config.ppo.gamma))
            steps = max(steps, len(r["action"]))
            total += float(np.sum(rewards))
        record = result.summary.records[self.team]
        return {"steps": steps, "agree": agree / max(labelled, 1), "record": record, "return": total / a.n_slots}

    # ------------------------------------------------------------ training
    def _train(self) -> dict[str, float]:
        obs = torch.as_tensor(np.concatenate(self._data["obs"]))
        style = torch.as_tensor(np.concatenate(self._data["style"]))
        mask = torch.as_tensor(np.concatenate(self._data["mask"]))
        action = torch.as_tensor(np.concatenate(self._data["action"]))
        returns = torch.as_tensor(np.concatenate(self._data["returns"]))
        state = torch.as_tensor(np.concatenate(self._data["state"])) if self._centralized else None
        ids = torch.as_tensor(np.concatenate(self._data["ids"]))
        if self.net.value_norm:
            self.net.update_value_norm(returns, beta=0.0)  # the statistics of every return so far
        scale = self.net.value_scale if self.net.value_norm else returns.std(0).clamp_min(1e-3)
        n, cfg = len(action), self.imitation
        weights = action_share_weights(action, self.net.n_actions, cfg.balance) if cfg.balance > 0 else None
        losses, accuracy = [], []
        for _ in range(cfg.epochs):
            order = torch.randperm(n, generator=self.generator)
            for start in range(0, n, cfg.batch_size):
                rows = order[start:start + cfg.batch_size]
                logits, values = self.net(obs[rows], style[rows], mask[rows], ids[rows],
                                          state[rows] if state is not None else None)
                policy_loss = torch.nn.functional.cross_entropy(logits, action[rows], weight=weights)
                value_loss = (((values - returns[rows]) / scale) ** 2).mean()
                loss = policy_loss + cfg.value_coef * value_loss
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                losses.append((policy_loss.item(), value_loss.item()))
                accuracy.append(float((logits.argmax(-1) == action[rows]).float().mean()))
        last = max(1, len(losses) // cfg.epochs)  # the last epoch's batches
        return {"states": n, "policy_loss": float(np.mean([p for p, _ in losses[-last:]])),
                "value_loss": float(np.mean([v for _, v in losses[-last:]])),
                "train_accuracy": float(np.mean(accuracy[-last:]))}

    # ------------------------------------------------------------ the loop
    def run(self, progress: Callable[[dict], None] | None = None) -> list[dict]:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        (self.run_dir / "config.json").write_text(json.dumps(
            {**self.config.to_dict(), "imitation": asdict(self.imitation),
             "teacher_settings": teacher_settings_from_env()}, indent=2))
        for round_index in range(self.imitation.rounds):
            started = time.perf_counter()
            share = 1.0 if round_index == 0 else self.imitation.beta ** round_index
            episodes = [self._episode(share, int(np.random.SeedSequence([self.config.seed, round_index, e])
                                                 .generate_state(1)[0]))
                        for e in range(self.imitation.episodes)]
            trained = self._train()
            records = [e["record"] for e in episodes]
            line = {"round": round_index, "teacher_share": share, "episodes": len(episodes),
                    "steps": int(sum(e["steps"] for e in episodes)),
                    "policy_agrees": float(np.mean([e["agree"] for e in episodes])),
                    "mean_return": float(np.mean([e["return"] for e in episodes])),
                    # What the scenario's episode record holds: highway's crashes, football's goals.
                    "crashed": float(np.mean([r["crashed"] for r in records])) if "crashed" in records[0] else None,
                    "goals": float(np.mean([r["goals_for"] for r in records])) if "goals_for" in records[0] else None,
                    "seconds": time.perf_counter() - started, **trained}
            self.history.append(line)
            with open(self.run_dir / LOG, "a") as file:
                file.write(json.dumps(line) + "\n")
            self.save()
            if progress is not None:
                progress(line)
        return self.history

    def save(self) -> None:
        meta = network_meta(self.net, self.config.scenario, self.config.network, self.adapter.state_dim,
                            self.config.env_version)
        meta["acting"] = self.imitation.acting
        save_policy(self.run_dir / POLICY, self.net, meta, {"imitation": self.history})

    def close(self) -> None:
        self.adapter.close()


def teacher_agreement(net: StyleActorCritic, adapter: Any, teacher: Any, seeds: list[int], opponent: str = "agents",
                      kind_of: Callable[[Any, int, int], tuple[str, str]] | None = None,
                      max_steps: int | None = None) -> dict[str, dict[str, float]]:
    """How closely ``net`` copies ``teacher`` on the teacher's own episodes (one per seed, the teacher acting).

    At every live agent's state: whether the policy's most likely action is the teacher's, and the probability
    it gives the teacher's action. Returns, per group, ``{"states", "greedy", "prob"}``: ``all``, each state
    kind and each ``state kind/action kind`` that ``kind_of(env, slot, teacher_action)`` names (without it,
    every state is ``all`` and the action kind the action's number). The states are round 0 of DAgger's (the
    teacher's drives), so this measures the copy where the teacher goes, not where the copy goes.
    """
    sums: dict[str, list[float]] = {}

    def add(key: str, agrees: bool, prob: float) -> None:
        entry = sums.setdefault(key, [0.0, 0.0, 0.0])
        entry[0] += 1.0
        entry[1] += float(agrees)
        entry[2] += prob

    centralized = adapter.state_dim is not None
    for seed in seeds:
        arrays = adapter.reset(int(seed), opponent)
        teacher.reset()
        steps = 0
        while True:
            labels = teacher_actions(teacher, adapter.env, adapter.n_slots)
            with torch.no_grad():
                logits, _ = net(torch.as_tensor(arrays.obs), torch.as_tensor(arrays.style),
                                torch.as_tensor(arrays.mask), torch.as_tensor(adapter.slot_ids),
                                torch.as_tensor(arrays.state) if centralized else None)
            probs = torch.softmax(logits, -1).numpy()
            greedy = logits.argmax(-1).numpy()
            for slot in np.flatnonzero(arrays.live):
                label = int(labels[slot])
                state, action = kind_of(adapter.env, int(slot), label) if kind_of else ("all", str(label))
                agrees, prob = bool(greedy[slot] == label), float(probs[slot, label])
                for key in {"all", state, f"{state}/{action}"}:
                    add(key, agrees, prob)
            result = adapter.step(labels)
            arrays, steps = result.arrays, steps + 1
            if result.done or (max_steps is not None and steps >= max_steps):
                break
    return {key: {"states": int(n), "greedy": agree / n, "prob": prob / n} for key, (n, agree, prob) in sums.items()}
