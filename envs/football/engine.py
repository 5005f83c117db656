"""The Google Research Football engine, driven directly.

We step gfootball's ``FootballEnvCore`` rather than its ``FootballEnv``
wrapper: the wrapper deep-copies and, for right-side players, rotates the whole
raw observation once per controlled player, work our feature encoder does
once per team with numpy. What stays from the wrapper is its contract for
right-side agents: they see the pitch mirrored, so their directional actions
and sticky-action bits are mirrored here too (gfootball does the same in
``FootballEnv._get_actions``).

Custom scenarios are registered as in-memory modules under
``gfootball.scenarios.<level>``, which is where gfootball's scenario builder
imports them from; nothing is written into site-packages.
"""

from __future__ import annotations

import os
import sys
import types
from typing import Any, Callable

import numpy as np

# The engine prints through absl; keep its per-episode log lines quiet.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

N_ACTIONS = 19  # gfootball's default action set
BUILTIN_AI_ACTION = 19  # action 19 of the "v2" set hands a player to the built-in AI
ACTION_NAMES = (
    "idle", "left", "top_left", "top", "top_right", "right", "bottom_right", "bottom", "bottom_left",
    "long_pass", "high_pass", "short_pass", "shot", "sprint", "release_direction", "release_sprint",
    "sliding", "dribble", "release_dribble",
)
STICKY_NAMES = ("left", "top_left", "top", "top_right", "right", "bottom_right", "bottom", "bottom_left",
                "sprint", "dribble")
GAME_MODES = ("normal", "kick_off", "goal_kick", "free_kick", "corner", "throw_in", "penalty")

# Rotating the pitch by 180 degrees swaps opposite directions: 1<->5, 2<->6, 3<->7, 4<->8.
MIRROR_ACTION = np.array([0, 5, 6, 7, 8, 1, 2, 3, 4, *range(9, BUILTIN_AI_ACTION + 1)], dtype=np.int64)
# Sticky bits 0-7 are the eight directions in the same order.
MIRROR_STICKY = np.array([4, 5, 6, 7, 0, 1, 2, 3, 8, 9], dtype=np.int64)

RawObservation = dict[str, Any]


def register_scenario(level: str, build_scenario: Callable[[Any], None]) -> None:
    """Make ``build_scenario(builder)`` loadable by gfootball as ``level``."""
    import gfootball.scenarios  # noqa: F401  (the parent package must be imported first)

    name = f"gfootball.scenarios.{level}"
    module = sys.modules.get(name)
    if module is None:
        module = types.ModuleType(name)
        sys.modules[name] = module
    module.build_scenario = build_scenario


class Engine:
    """One gfootball engine with ``n_left`` and ``n_right`` agent-controlled players."""

    def __init__(self, level: str, n_left: int, n_right: int) -> None:
        try:
            from gfootball.env import config as gf_config
            from gfootball.env import football_env_core
        except ImportError as error:  # pragma: no cover - depends on the install
            raise ImportError(
                "gfootball is not installed: run scripts/setup.sh (it builds gfootball 2.10.2 from source)"
            ) from error
        players = f"agent:left_players={n_left},right_players={n_right}"
        self._config = gf_config.Config({
            "level": level,
            "action_set": "v2",
            "players": [players],
            "real_time": False,
            "game_engine_random_seed": 0,
            "reverse_team_processing": False,
        })
        self.n_left, self.n_right = n_left, n_right
        self._core = football_env_core.FootballEnvCore(self._config)
        self.done = True

    def reset(self, seed: int) -> RawObservation:
        """Start an episode whose engine randomness comes from ``seed``."""
        # gfootball reads the seed at every reset but fixes the processing order
        # on the first one only; pin both so episodes depend on the seed alone.
        self._config["game_engine_random_seed"] = int(seed) % 2_000_000_000
        self._config["reverse_team_processing"] = bool(seed % 2)
        self._core.reset()
        self.done = False
        return self._core._observation

    def step(self, left_actions: np.ndarray, right_actions: np.ndarray) -> RawObservation:
        """Advance one step (100 ms of game time); right-side actions are in their mirrored frame."""
        actions = np.concatenate([left_actions, MIRROR_ACTION[right_actions]]).tolist()
        observation, _, done, _ = self._core.step(actions)
        self.done = bool(done)
        return observation

    def close(self) -> None:
        if self._core is not None:
            self._core.close()
            self._core = None
