"""``lcmsp/HighwayStyle-v3``: v2 behind a safety shield (:mod:`envs.highway.shield`).

Every highway policy trained here either gave up what its styles ask for to
stop crashing (lane changes, Speed's range) or kept them and crashed in a
quarter to a half of its episodes; a copy of the scripted driver crashed mostly
where the driver brakes or changes lanes on exact gaps (docs/training.md). v3
takes those decisions out of the crash: before each step the shield replaces an
action that leads into a collision it can see (a lane change into a closing
gap, no braking inside the braking margins, speeding up without room) by a safe
one, and the env steps with that. The policy still chooses every action the
shield lets through, and pays for each it does not:

=========  ================================================================
term       value per step
=========  ================================================================
shield     ``-shield_cost`` on a step whose action the shield replaced
(others)   v2's (v1's terms, :mod:`envs.highway.rewards_v1`)
=========  ================================================================

``info["shielded"]`` says whether this step's action was replaced,
``info["action_taken"]`` what was done instead and ``info["shield_overrides"]``
how many actions were replaced in the episode so far; the episode metrics'
``shield_share`` is the share of steps replaced (what evaluation reports). The observation, the
simulation, the metrics (of the action taken) and the criteria are v2's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs.highway.metrics import EpisodeMetrics, StepMetrics
from envs.highway.rewards_v1 import TERMS
from envs.highway.shield import SafetyShield, ShieldSettings
from envs.highway.style_env_v1 import HighwayStyleConfigV1
from envs.highway.style_env_v2 import HighwayStyleEnvV2

TERMS_V3: tuple[str, ...] = TERMS + ("shield",)
"""The v3 reward terms, in the order of ``info["reward_terms"]``."""


@dataclass(frozen=True)
class HighwayStyleConfigV3(HighwayStyleConfigV1):
    """v1's settings, the shield's margins and the cost of an override."""

    shield: ShieldSettings = field(default_factory=ShieldSettings)
    """The shield's margins."""
    shield_cost: float = 0.4
    """Paid on every step whose action the shield replaced: half a step of the best driving (0.8)."""


class HighwayStyleEnvV3(HighwayStyleEnvV2):
    """v2 behind the safety shield (module docstring)."""

    reward_term_names = TERMS_V3

    def __init__(self, config: HighwayStyleConfigV3 | None = None, render_mode: str | None = None,
                 **overrides: Any) -> None:
        config = config or HighwayStyleConfigV3()
        if not isinstance(config, HighwayStyleConfigV3):
            raise ValueError("HighwayStyle-v3 needs a HighwayStyleConfigV3 (the shield's settings)")
        if config.shield_cost < 0:
            raise ValueError(f"shield_cost = {config.shield_cost} must be 0 or more: it is a cost")
        super().__init__(config, render_mode, **overrides)
        self._shield = SafetyShield(self.config.shield)
        self._shield_steps: list[bool] = []  # per step of the episode: was its action replaced

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        observation, info = super().reset(seed=seed, options=options)
        self._shield_steps = []
        return observation, {**info, "shield_overrides": 0}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        sim = self._sim
        taken = self._shield.filter(sim.road, sim.vehicle, self.config.lanes_count, int(action))
        self._shield_steps.append(taken != int(action))
        observation, reward, terminated, truncated, info = super().step(taken)
        info.update(shielded=self._shield_steps[-1], action_taken=taken, shield_overrides=self.shield_overrides)
        return observation, reward, terminated, truncated, info

    @property
    def shield_overrides(self) -> int:
        """How many of this episode's actions the shield replaced."""
        return sum(self._shield_steps)

    def episode_metrics(self, since: int = 0) -> EpisodeMetrics:
        summary = super().episode_metrics(since)
        replaced = self._shield_steps[since:]
        return dataclasses.replace(summary, shield_share=float(np.mean(replaced)) if replaced else math.nan)

    def _reward_terms(self, metrics: StepMetrics) -> dict[str, float]:
        terms = super()._reward_terms(metrics)
        terms["shield"] = -self.config.shield_cost * float(self._shield_steps[-1])
        return terms
