"""Opponents for 5v5 self-play (paper section 5.3) and their Elo-style ratings.

Sampling rule, per new episode: with probability ``latest_prob`` the learner
plays itself (both teams learn); with probability ``builtin_prob`` the
built-in AI at a difficulty drawn uniformly from ``builtin_difficulties``;
otherwise a past snapshot drawn uniformly from the pool (the latest policy if
the pool is still empty). Snapshots are frozen copies of the learner taken
every ``snapshot_every`` updates; the oldest is dropped past ``pool_size``.

Ratings: the learner and each opponent start at 1,000; after every finished
episode both move by ``k * (score - expected)``, with score 1 / 0.5 / 0 for a
win / draw / loss and ``expected = 1 / (1 + 10 ** ((r_opp - r_learner) / 400))``.
The learner's rating against itself is not updated.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from marl.config import SelfPlayConfig
from marl.networks import StyleActorCritic
from marl.envgroup import SELF

INITIAL_RATING = 1000.0


@dataclass
class OpponentRecord:
    rating: float = INITIAL_RATING
    games: int = 0
    wins: int = 0
    draws: int = 0
    losses: int = 0

    @property
    def win_rate(self) -> float:
        return self.wins / self.games if self.games else 0.0


@dataclass
class OpponentPool:
    config: SelfPlayConfig
    enabled: bool
    snapshots: dict[str, dict] = field(default_factory=dict)  # name -> state_dict
    records: dict[str, OpponentRecord] = field(default_factory=dict)
    learner_rating: float = INITIAL_RATING

    def sample(self, rng: np.random.Generator) -> str:
        """The opponent of one new episode, by the rule in the module docstring."""
        if not self.enabled:
            return SELF
        draw = rng.random()
        if draw < self.config.latest_prob:
            return SELF
        if draw < self.config.latest_prob + self.config.builtin_prob and self.config.builtin_difficulties:
            difficulty = self.config.builtin_difficulties[int(rng.integers(len(self.config.builtin_difficulties)))]
            return f"builtin:{difficulty:g}"
        if not self.snapshots:
            return SELF
        names = sorted(self.snapshots)
        return names[int(rng.integers(len(names)))]

    def add_snapshot(self, update: int, net: StyleActorCritic) -> str:
        name = f"snapshot_{update:06d}"
        self.snapshots[name] = copy.deepcopy(net.state_dict())
        while len(self.snapshots) > self.config.pool_size:
            del self.snapshots[min(self.snapshots)]
        return name

    def record(self, opponent: str, result: int) -> None:
        """Log one finished episode of the learner (team 0) against ``opponent``; result in {1, 0, -1}."""
        entry = self.records.setdefault(opponent, OpponentRecord())
        entry.games += 1
        entry.wins += result > 0
        entry.draws += result == 0
        entry.losses += result < 0
        if opponent == SELF:
            return
        expected = 1.0 / (1.0 + 10 ** ((entry.rating - self.learner_rating) / 400.0))
        score = (result + 1) / 2.0
        self.learner_rating += self.config.elo_k * (score - expected)
        entry.rating -= self.config.elo_k * (score - expected)

    def state_dict(self) -> dict:
        return {"snapshots": self.snapshots, "learner_rating": self.learner_rating,
                "records": {name: vars(record).copy() for name, record in self.records.items()}}

    def load_state_dict(self, state: dict) -> None:
        self.snapshots = dict(state["snapshots"])
        self.learner_rating = float(state["learner_rating"])
        self.records = {name: OpponentRecord(**values) for name, values in state["records"].items()}
