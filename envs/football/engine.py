"""The Google Research Football engine, driven directly.

gfootball's ``FootballEnv`` wraps its ``FootballEnvCore``, and both do
per-step Python work that a training env does not need: the wrapper
deep-copies (and for right-side players rotates) the raw observation once per
controlled player, and the core deep-copies it again into a trace used only
for dumps and videos. :class:`Engine` builds gfootball's core (so the C++
engine, its scenario builder and its raw observation are stock) but steps the
game itself with the engine's own calls (``perform_action``, ``step``, and a
reader of the engine's state that builds the core's raw observation in fewer Python
calls, tested equal to the core's own) and keeps the core's episode rules: the game ends
after ``game_duration`` steps, or at a goal when the scenario says so, and a
restart that agents stall for ``STALL_STEPS`` steps is forced.

What stays from the wrapper is its contract for right-side agents: they see
the pitch mirrored, so their directional actions and sticky-action bits are
mirrored here too (gfootball does the same in ``FootballEnv._get_actions``).

Custom scenarios are registered as in-memory modules under
``gfootball.scenarios.<level>``, which is where gfootball's scenario builder
imports them from; nothing is written into site-packages.

gfootball imports gym, whose 0.26.2 release prints a "Gym has been
unmaintained" notice on every import with no switch to turn it off; the first
import here drops that notice and passes on anything else written to stderr.
"""

from __future__ import annotations

import contextlib
import io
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

STALL_STEPS = 20  # steps of stopped play after which a restart is forced
_SHORT_PASS, _LEFT, _RIGHT = 11, 1, 5


def import_gym_quietly() -> None:
    """Import gym (for gfootball) without its deprecation notice; any other stderr output is passed on."""
    if "gym" in sys.modules:
        return
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            import gym  # noqa: F401
    except ImportError:
        pass  # gfootball's own import reports what is missing
    finally:
        sys.stderr.write(without_gym_notice(captured.getvalue()))


def without_gym_notice(text: str) -> str:
    """``text`` less gym's "Gym has been unmaintained" notices (the texts gym_notices holds)."""
    try:
        from gym_notices.notices import notices
    except ImportError:
        return text
    for notice in set(notices.values()):
        text = text.replace(notice + "\n", "")
    return text


def register_scenario(level: str, build_scenario: Callable[[Any], None]) -> None:
    """Make ``build_scenario(builder)`` loadable by gfootball as ``level``."""
    import_gym_quietly()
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
        import_gym_quietly()
        try:
            from gfootball.env import config as gf_config
            from gfootball.env import football_env_core
        except ImportError as error:  # pragma: no cover - depends on the install
            raise ImportError(
                "gfootball is not installed: run scripts/setup.sh (it builds gfootball 2.10.2 from source)"
            ) from error
        players = f"agent:left_players={n_left}" + (f",right_players={n_right}" if n_right else "")
        self._config = gf_config.Config({
            "level": level,
            "action_set": "v2",
            "players": [players],
            "real_time": False,
            "game_engine_random_seed": 0,
            "reverse_team_processing": False,
        })
        from gfootball.env import football_action_set
        from gfootball_engine import GameState

        self.n_left, self.n_right = n_left, n_right
        self._core = football_env_core.FootballEnvCore(self._config)
        self._game = self._core._env
        self._game_done = GameState.game_done
        self._backend = [a._backend_action for a in football_action_set.action_set_dict["v2"]]
        self._sides = [True] * n_left + [False] * n_right
        self._slots = list(range(n_left)) + list(range(n_right))
        self._sticky = [a._backend_action for a in self._core._sticky_actions]
        self.steps = 0
        self.done = True

    def reset(self, seed: int) -> RawObservation:
        """Start an episode whose engine randomness comes from ``seed``."""
        # gfootball reads the seed at every reset but fixes the processing order
        # on the first one only; pin both so episodes depend on the seed alone.
        self._config["game_engine_random_seed"] = int(seed) % 2_000_000_000
        self._config["reverse_team_processing"] = bool(seed % 2)
        self._core.reset()
        self._game.waiting_for_game_count = 0
        self.steps = 0
        self.done = False
        return self._core._observation

    def step(self, left_actions: np.ndarray, right_actions: np.ndarray) -> RawObservation:
        """Advance one step (100 ms of game time); right-side actions are in their mirrored frame."""
        if self.done:
            raise RuntimeError("the episode is over; reset the engine first")
        game, core = self._game, self._core
        actions = np.concatenate([left_actions, MIRROR_ACTION[right_actions]]).tolist()
        stalled = game.waiting_for_game_count
        if stalled >= STALL_STEPS:
            actions = self._unstall(actions, stalled, core._observation)
        for action, left, slot in zip(actions, self._sides, self._slots):
            game.perform_action(self._backend[action], left, slot)
        while True:
            game.step()
            if self._read_observation():
                break
        observation = core._observation
        config = game.config
        self.steps += 1
        if observation["game_mode"] != 0:
            game.waiting_for_game_count = stalled + 1
        else:
            game.waiting_for_game_count = 0
        scored = observation["score"][0] > 0 or observation["score"][1] > 0
        if self.steps >= config.game_duration or (config.end_episode_on_score and scored):
            game.state = self._game_done
            self.done = True
        return observation

    def _read_observation(self) -> bool:
        """The core's ``_retrieve_observation`` in fewer Python calls: the same dict (keys, values, dtypes,
        shapes) into ``core._observation``, each engine attribute read once; returns whether play is on.
        A rendering core keeps gfootball's own reader, which also grabs the frame."""
        core, game = self._core, self._game
        if game.game_config.render:
            return core._retrieve_observation()
        info = game.get_info()
        b, d, r = info.ball_position, info.ball_direction, info.ball_rotation
        result: RawObservation = {"ball": np.array((b[0], b[1], b[2])), "ball_direction": np.array((d[0], d[1], d[2])),
                                  "ball_rotation": np.array((r[0], r[1], r[2]))}
        for name, players in (("left_team", info.left_team), ("right_team", info.right_team)):
            positions, directions, tired, active, cards, roles, designated = [], [], [], [], [], [], -1
            for index, player in enumerate(players):
                p = player.position
                positions.append((p[0], p[1]))
                p = player.direction
                directions.append((p[0], p[1]))
                tired.append(player.tired_factor)
                active.append(player.is_active)
                cards.append(player.has_card)
                roles.append(player.role)
                if player.designated_player:
                    designated = index
            result[name] = np.array(positions).reshape(-1, 2)
            result[f"{name}_direction"] = np.array(directions).reshape(-1, 2)
            result[f"{name}_tired_factor"] = np.array(tired)
            result[f"{name}_active"] = np.array(active)
            result[f"{name}_yellow_card"] = np.array(cards)
            result[f"{name}_roles"] = np.array(roles)
            result[f"{name}_designated_player"] = designated
        for side, left, controllers, agents in (("left", True, info.left_controllers, game.config.left_agents),
                                                ("right", False, info.right_controllers, game.config.right_agents)):
            result[f"{side}_agent_sticky_actions"] = [
                np.array([game.sticky_action_state(a, left, i) for a in self._sticky], dtype=np.uint8)
                for i in range(agents)]
            result[f"{side}_agent_controlled_player"] = [controllers[i].controlled_player for i in range(agents)]
        result["game_mode"] = int(info.game_mode)
        result["score"] = [info.left_goals, info.right_goals]
        result["ball_owned_team"] = info.ball_owned_team
        result["ball_owned_player"] = info.ball_owned_player
        result["steps_left"] = game.config.game_duration - info.step
        core._observation = result
        core._step = info.step
        return info.is_in_play

    def end(self) -> None:
        """End the episode now (the env's own rule: an agent's player was sent off)."""
        self._game.state = self._game_done
        self.done = True

    def _unstall(self, actions: list[int], stalled: int, observation: RawObservation) -> list[int]:
        """Force a restart that agents hold up: everyone short-passes once, then the taker walks sideways."""
        if stalled == STALL_STEPS:
            return [_SHORT_PASS] * len(actions)
        forced = [0] * len(actions)
        owner_team = observation["ball_owned_team"]
        for index, (left, slot) in enumerate(zip(self._sides, self._slots)):
            controlled = observation["left_agent_controlled_player" if left else "right_agent_controlled_player"]
            if owner_team == (0 if left else 1) and controlled[slot] == observation["ball_owned_player"]:
                forced[index] = _LEFT if (stalled < STALL_STEPS + 10) == left else _RIGHT
        return forced

    @property
    def last_observation(self) -> RawObservation:
        return self._core._observation

    def close(self) -> None:
        if self._core is not None:
            self._core.close()
            self._core = None
