"""Single-agent gymnasium views of the football scenarios: one agent controls the whole team.

Registered as ``lcmsp/GRFSinglePlayer-v0``, ``lcmsp/GRFTwoPlayer-v0`` and
``lcmsp/GRF5v5-v0``. The gymnasium agent is ``team_0`` of the PettingZoo env,
playing against gfootball's built-in AI (in 5v5 too); it picks an action for
every one of its outfield players each step, so the scenario is the same as
the multi-agent one with a centralized controller (no teammate is handed to the
AI):

| id | action space | ``observation`` | ``action_mask`` | ``style`` |
|---|---|---|---|---|
| ``lcmsp/GRFSinglePlayer-v0`` | ``Discrete(19)`` | (142,) | (19,) | (spec dim,) |
| ``lcmsp/GRFTwoPlayer-v0`` | ``MultiDiscrete([19, 19])`` | (2, 169) | (2, 19) | (2, spec dim) |
| ``lcmsp/GRF5v5-v0`` | ``MultiDiscrete([19] * 4)`` | (4, 221) | (4, 19) | (4, spec dim) |

The observation is a ``Dict`` with those keys; row ``i`` is player ``i``
(``team_0_player_i``). Styles are as in the PettingZoo env:
``reset(options={"style": S})`` gives the team style ``S``, ``{"styles":
{"team_0_player_1": S1}}`` sets one player, otherwise one is drawn per episode;
:meth:`FootballTeamEnv.set_style` changes it mid-episode.

The reward is the mean of the players' rewards (they are equal while the
players share a style: reward terms are the team's). ``info["reward_terms"]``
is the mean of each named term, ``info["players"]`` the PettingZoo infos by
agent, and the last step has ``info["episode_metrics"]``.

Illegal actions are replaced by idle by default (``invalid_action="idle"``,
reported in ``info["players"][agent]["replaced_action"]``), since gymnasium
code expects every action of the space to be accepted; sample legal ones with
``env.action_space.sample(mask=...)``, or build with ``invalid_action="raise"``.
:meth:`FootballTeamEnv.action_masks` gives the latest mask in the flat form
sb3-contrib's ``MaskablePPO`` reads (the players' rows one after another).

``render_mode="rgb_array"`` draws the pitch from above (``FootballStyleEnv.render``).
"""

from __future__ import annotations

from typing import Any, Mapping

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.registry import parallel_env

TEAM = "team_0"


class FootballTeamEnv(gym.Env):
    """A football scenario as a gymnasium env whose one agent controls every outfield player of ``team_0``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str,
        opponent_difficulty: float = 0.05,
        invalid_action: str = "idle",
        render_mode: str | None = None,
    ) -> None:
        """
        Args:
            scenario: a name of :data:`envs.registry.FOOTBALL_ENVS`.
            opponent_difficulty: the built-in AI's difficulty in [0, 1].
            invalid_action: ``"idle"`` or ``"raise"``, as in ``FootballStyleEnv``.
            render_mode: ``None`` or ``"rgb_array"``.
        """
        super().__init__()
        self.parallel_env = parallel_env(scenario, opponent="builtin_ai", opponent_difficulty=opponent_difficulty,
                                         invalid_action=invalid_action, render_mode=render_mode)
        self.render_mode = render_mode
        self.players = list(self.parallel_env.possible_agents)
        player_space = self.parallel_env.observation_space(self.players[0])
        n_actions = int(self.parallel_env.action_space(self.players[0]).n)
        # One player keeps the PettingZoo agent's spaces; a team stacks them, one row per player.
        self._single = len(self.players) == 1
        if self._single:
            self.observation_space = player_space
            self.action_space = spaces.Discrete(n_actions)
        else:
            self.observation_space = spaces.Dict({
                key: _stacked(box, len(self.players)) for key, box in player_space.spaces.items()
            })
            self.action_space = spaces.MultiDiscrete([n_actions] * len(self.players))
        self._last_observation: dict[str, np.ndarray] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; ``options`` takes ``"style"`` and ``"styles"`` as the PettingZoo env does."""
        super().reset(seed=seed)
        observations, infos = self.parallel_env.reset(seed=seed, options=options)
        self._last_observation = self._team_observation(observations)
        return self._last_observation, {"side": infos[self.players[0]]["side"], "players": infos}

    def step(self, action):
        """One step (100 ms of game time) with one action per player; terminated at the end of the match or a goal."""
        actions = [int(action)] if self._single else [int(a) for a in np.asarray(action).reshape(-1)]
        if len(actions) != len(self.players):
            raise ValueError(f"need {len(self.players)} actions (one per player), got {action!r}")
        observations, rewards, terminations, _, infos = self.parallel_env.step(dict(zip(self.players, actions)))
        terms = [infos[agent]["reward_terms"] for agent in self.players]
        info: dict[str, Any] = {
            "reward_terms": {name: float(np.mean([t[name] for t in terms])) for name in terms[0]},
            "players": infos,
        }
        if "episode_metrics" in infos[self.players[0]]:
            info["episode_metrics"] = infos[self.players[0]]["episode_metrics"]
        reward = float(np.mean([rewards[agent] for agent in self.players]))
        terminated = all(terminations.values())
        self._last_observation = self._team_observation(observations)
        return self._last_observation, reward, terminated, False, info

    def action_masks(self) -> np.ndarray:
        """Which actions are legal now, as bools: (19,), or every player's 19 one after another (sb3-contrib's form)."""
        if self._last_observation is None:
            raise ValueError("action_masks() needs an observation: call reset() first")
        return self._last_observation["action_mask"].reshape(-1).astype(bool)

    def render(self) -> np.ndarray | None:
        """The latest frame as an RGB array, with ``render_mode="rgb_array"``."""
        return self.parallel_env.render()

    def close(self) -> None:
        self.parallel_env.close()

    # ----------------------------------------------------------------- style
    def set_style(self, style: Mapping[str, float] | np.ndarray, player: int | None = None) -> None:
        """Give the team (or player ``player`` only) a new style; the next step uses it."""
        self.parallel_env.set_style(TEAM if player is None else self.players[player], style)

    @property
    def style(self) -> np.ndarray:
        """The style vector, or one row per player in a team (copies)."""
        rows = [self.parallel_env.style(agent) for agent in self.players]
        return rows[0] if self._single else np.stack(rows)

    def _team_observation(self, observations: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        if self._single:
            return observations[self.players[0]]
        return {key: np.stack([observations[agent][key] for agent in self.players]) for key in self.observation_space}


def _stacked(box: spaces.Box, n: int) -> spaces.Box:
    """``box`` repeated ``n`` times along a new first axis."""
    return spaces.Box(np.broadcast_to(box.low, (n,) + box.shape), np.broadcast_to(box.high, (n,) + box.shape),
                      dtype=box.dtype)
