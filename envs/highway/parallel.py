"""The highway style env as a one-agent PettingZoo ``ParallelEnv``, so every scenario is played the same way.

The one agent is ``"ego"``, and its team is ``"ego"`` too. Its observation has
the same three keys as a football agent's: ``observation`` (the Kinematics
features), ``style`` and ``action_mask`` (all five actions are always legal).
``set_style(target, style)``, ``style(agent)`` and ``team_stats(team)`` have
the football envs' signatures. The gymnasium env underneath is ``env.inner``.
When the episode ends, ``agents`` becomes empty, as in PettingZoo.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from envs.highway.metrics import EpisodeMetrics
from envs.styles import HIGHWAY

AGENT = "ego"


class HighwayParallelEnv(ParallelEnv):
    """One ego car (see the module docstring); ``inner`` is a ``HighwayStyleEnv`` (any version)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10, "is_parallelizable": True}
    possible_agents = [AGENT]
    teams = (AGENT,)

    def __init__(self, inner) -> None:
        self.inner = inner
        self.spec = HIGHWAY
        self.render_mode = inner.render_mode
        self.reward_term_names = tuple(inner.reward_term_names)
        self.agents: list[str] = []
        self.n_actions = int(inner.action_space.n)
        self._obs_dim = int(inner.observation_space.shape[0]) - HIGHWAY.dim
        low, high = inner.observation_space.low, inner.observation_space.high
        self._space = spaces.Dict({
            "observation": spaces.Box(low[:self._obs_dim], high[:self._obs_dim], dtype=np.float32),
            "style": spaces.Box(0.0, 1.0, (HIGHWAY.dim,), dtype=np.float32),
            "action_mask": spaces.Box(0, 1, (self.n_actions,), dtype=np.int8),
        })
        self._mask = np.ones(self.n_actions, dtype=np.int8)

    def observation_space(self, agent: str) -> spaces.Dict:
        self._check(agent)
        return self._space

    def action_space(self, agent: str) -> spaces.Discrete:
        self._check(agent)
        return self.inner.action_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        """``options``: ``{"styles": {"ego": style}}`` (the football form) or ``{"style": style}``."""
        options = dict(options or {})
        styles = options.pop("styles", None) or {}
        unknown = set(styles) - {AGENT}
        if unknown:
            raise ValueError(f"unknown style targets {sorted(unknown)}; highway has one agent, 'ego'")
        if AGENT in styles:
            options["style"] = styles[AGENT]
        observation, info = self.inner.reset(seed=seed, options=options or None)
        self.agents = [AGENT]
        return {AGENT: self._split(observation)}, {AGENT: info}

    def step(self, actions: Mapping[str, int]):
        if not self.agents:
            raise ValueError("the episode has ended: call reset() before step()")
        if set(actions) != {AGENT}:
            raise ValueError(f"highway takes one action, for 'ego'; got actions for {sorted(actions)}")
        observation, reward, terminated, truncated, info = self.inner.step(int(actions[AGENT]))
        if terminated or truncated:
            self.agents = []
        return ({AGENT: self._split(observation)}, {AGENT: float(reward)}, {AGENT: bool(terminated)},
                {AGENT: bool(truncated)}, {AGENT: info})

    def set_style(self, target: str | None, style: Any) -> None:
        """Give the ego car a new style (``target`` is ``"ego"`` or None); the next step uses it."""
        if target not in (None, AGENT):
            raise ValueError(f"unknown style target {target!r}; highway has one agent, 'ego'")
        self.inner.set_style(style)

    def style(self, agent: str = AGENT) -> np.ndarray:
        self._check(agent)
        return self.inner.style

    def team_stats(self, team: str = AGENT, since: int = 0) -> EpisodeMetrics:
        """The Table 3 / Table 10 indicators of the steps since the last reset (from step ``since`` on)."""
        self._check(team)
        return self.inner.episode_metrics(since)

    def render(self) -> np.ndarray | None:
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()

    def _split(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        observation = np.asarray(observation, dtype=np.float32)
        return {"observation": observation[:self._obs_dim], "style": observation[self._obs_dim:].copy(),
                "action_mask": self._mask.copy()}

    def _check(self, agent: str) -> None:
        if agent != AGENT:
            raise ValueError(f"unknown agent {agent!r}; highway has one agent, 'ego'")
