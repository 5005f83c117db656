"""The football scenarios as one PettingZoo ``ParallelEnv``, configured per scenario.

Agents are named by team, not by pitch side: ``team_0_player_0`` ...
``team_1_player_3``. Each episode the env may put ``team_0`` on either side
(``FootballScenario.random_sides``); every agent sees the pitch from its own
team's side (attacking +x), so one policy serves both.

Each agent's observation is a dict: ``observation`` (the Table 4 features),
``action_mask`` (1 = legal, over the 19 default actions) and ``style`` (the
agent's style vector). ``state()`` is the global state from ``team_0``'s side;
``team_state(team)`` gives it from any team's side.

The built-in AI (goalkeepers, and ``team_1`` with ``opponent="builtin_ai"``)
plays at ``opponent_difficulty``; ``reset(options={"opponent_difficulty": d})``
changes it from that episode on.

Styles: ``reset(options={"style": S})`` gives every team style ``S``;
``options={"styles": {"team_1": S1, "team_0_player_2": S2}}`` sets teams or
single agents. ``S`` is a vector or a dict of named parameters (missing
names neutral). Whatever is not given is drawn by the style generator, one
style per team. :meth:`set_style` changes a style mid-episode.

``render_mode="rgb_array"`` makes :meth:`render` return the 2D top-down
drawing of :mod:`envs.football.render` (needs Pillow), captioned with
``team_0``'s style. The engine cannot be pickled, so the env pickles as its
recipe: a copy (``pickle``, ``copy.deepcopy``, SuperSuit's vector envs,
multiprocessing, Ray) is a fresh env built from the same scenario and
constructor arguments, not yet reset.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any, Mapping

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from envs.football.engine import ACTION_NAMES, BUILTIN_AI_ACTION, N_ACTIONS, Engine
from envs.football.events import EventDetector
from envs.football.features import FeatureEncoder, FeatureLayout
from envs.football.metrics import TeamStats, memory_values
from envs.football.render import FootballFrame, FootballRenderer, PitchLayout, caption_text
from envs.football.rewards import RewardModel
from envs.football.scenarios import FootballScenario, episode_plan, random_layout
from envs.football.team_view import OWNER_OWN, team_view
from envs.styles import StyleGenerator, get_spec

OPPONENTS = ("agents", "builtin_ai")
INVALID_ACTIONS = ("raise", "idle")
_KNOWN_OPTIONS = {"style", "styles", "opponent_difficulty"}


class FootballStyleEnv(ParallelEnv):
    """A GRF scenario with style-weighted, named reward terms for every agent."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "is_parallelizable": True}

    def __init__(
        self,
        scenario: FootballScenario,
        opponent: str | None = None,
        opponent_difficulty: float = 0.05,
        invalid_action: str = "raise",
        render_mode: str | None = None,
        render_width: int = 640,
        attack_start_share: float = 0.0,
        pass_start_share: float = 0.0,
    ) -> None:
        """
        Args:
            opponent: ``"agents"`` (both teams are agents; 5v5 default) or
                ``"builtin_ai"`` (``team_1`` is gfootball's AI; the only choice
                in the small scenarios).
            opponent_difficulty: the built-in AI's difficulty in [0, 1].
            invalid_action: ``"raise"`` (an illegal action is a ``ValueError``)
                or ``"idle"`` (it is replaced by idle and reported in
                ``infos[agent]["replaced_action"]``).
            render_mode: ``None`` or ``"rgb_array"`` (one step is 100 ms of game time: 10 frames per second).
            render_width: the drawn frame's width in pixels (its height follows the pitch's proportions).
            attack_start_share: a training curriculum (0, the paper's starts, by default): the share of
                episodes whose team_0 style asks for a shot type that start with the ball in the
                attacking part of the pitch (``envs.football.scenarios.ATTACK_BALL_X``), where a
                weak policy can find the goal. Only for scenarios with random layouts.
            pass_start_share: a second curriculum (0 by default): the share of episodes whose team_0
                style asks for passes that start with our other players a short pass from the first
                (``envs.football.scenarios.NEAR_TEAMMATE``) instead of anywhere on the pitch. Only for
                scenarios with random layouts and a pass style.
        """
        self._init_kwargs = {"opponent": opponent, "opponent_difficulty": opponent_difficulty,
                             "invalid_action": invalid_action, "render_mode": render_mode,
                             "render_width": render_width, "attack_start_share": attack_start_share,
                             "pass_start_share": pass_start_share}
        opponent = opponent or ("agents" if scenario.both_teams_can_be_agents else "builtin_ai")
        if opponent not in OPPONENTS:
            raise ValueError(f"opponent must be one of {OPPONENTS}, got {opponent!r}")
        if opponent == "agents" and not scenario.both_teams_can_be_agents:
            raise ValueError(f"{scenario.name}: the opposing team is always the built-in AI; use opponent='builtin_ai'")
        if invalid_action not in INVALID_ACTIONS:
            raise ValueError(f"invalid_action must be one of {INVALID_ACTIONS}, got {invalid_action!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.scenario = scenario
        self.spec = get_spec(scenario.spec_name)
        self.render_mode = render_mode
        self.render_caption: str | None = None
        """The text under the drawn pitch; None shows team_0's current style."""
        self._render_layout = PitchLayout(width=int(render_width))
        self._renderer: FootballRenderer | None = None
        self._invalid_action = invalid_action
        if not 0.0 <= attack_start_share <= 1.0:
            raise ValueError(f"attack_start_share must lie in [0, 1], got {attack_start_share}")
        if attack_start_share > 0.0 and not scenario.random_layout:
            raise ValueError(f"{scenario.name} starts from a fixed layout; attack_start_share needs random layouts")
        self._attack_start_share = float(attack_start_share)
        if not 0.0 <= pass_start_share <= 1.0:
            raise ValueError(f"pass_start_share must lie in [0, 1], got {pass_start_share}")
        if pass_start_share > 0.0 and not scenario.random_layout:
            raise ValueError(f"{scenario.name} starts from a fixed layout; pass_start_share needs random layouts")
        if pass_start_share > 0.0 and "pass" not in self.spec.names:
            raise ValueError(f"{scenario.name} has no pass style (a team of one cannot pass); "
                             "use pass_start_share 0 there")
        self._pass_start_share = float(pass_start_share)
        self.curriculum_start = False  # this episode started from a curriculum start, not the paper's starts
        self._plan = episode_plan(scenario)
        self._difficulty = self._check_difficulty(opponent_difficulty)

        n = scenario.outfield_per_team
        self.teams = ("team_0", "team_1") if opponent == "agents" else ("team_0",)
        self.possible_agents = [f"{team}_player_{i}" for team in self.teams for i in range(n)]
        self.agents: list[str] = []
        self._agent_team = {agent: self.teams.index(agent.rsplit("_player_", 1)[0]) for agent in self.possible_agents}
        self._team_slice = [slice(t * n, (t + 1) * n) for t in range(len(self.teams))]

        self.layout = FeatureLayout(n_own=scenario.players_per_team, n_opp=scenario.players_per_team,
                                    memory=scenario.memory_features, pass_lanes=scenario.pass_lane_features,
                                    pass_range=scenario.pass_range, lane_clearance=scenario.lane_clearance)
        self._encoder = FeatureEncoder(self.layout, scenario.game_duration)
        self._events = EventDetector(self._encoder.spacing)
        self.rewards = RewardModel(scenario.reward_terms, self.spec)
        self._generator = StyleGenerator(self.spec)
        self._styles = np.tile(self.spec.neutral(), (len(self.possible_agents), 1))
        self._weights = self.rewards.weights(self._styles)
        # When only our team can be agents (it always plays on the left), the right side has no agent
        # players at all: the engine's own AI plays it, which costs less than handing players to it.
        if not scenario.both_teams_can_be_agents and scenario.random_sides:
            raise ValueError(f"{scenario.name}: a scenario whose opponents are always the built-in AI keeps its sides")
        n_right = n if scenario.both_teams_can_be_agents else 0
        self._engine = Engine(scenario.level, n_left=n, n_right=n_right)
        self._rng = np.random.default_rng()
        self._team_side = [0, 1]
        self._masks = np.ones((len(self.possible_agents), N_ACTIONS), dtype=np.int8)
        self._stats: list[TeamStats] = [TeamStats(), TeamStats()]
        self._on_ball = [0, 0]  # per team: steps one of its agents has had the ball without a break
        self._ai_actions = [np.full(n, BUILTIN_AI_ACTION, dtype=np.int64),
                            np.full(n_right, BUILTIN_AI_ACTION, dtype=np.int64)]

    def __reduce__(self):
        from envs import registry

        name = self.scenario.name
        if name in registry.FOOTBALL_ENVS and registry.football_module(name).SCENARIO is self.scenario:
            # By name: the scenario's reward terms are lambdas, which the standard pickle cannot store.
            return (functools.partial(registry.parallel_env, name, **self._init_kwargs), ())
        return (functools.partial(type(self), self.scenario, **self._init_kwargs), ())

    @staticmethod
    def _check_difficulty(difficulty: float) -> float:
        if not 0.0 <= float(difficulty) <= 1.0:
            raise ValueError(f"opponent_difficulty must be in [0, 1], got {difficulty}")
        return float(difficulty)

    # ------------------------------------------------------------- spaces
    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Dict:
        self._check_agent(agent)
        return spaces.Dict({
            "observation": spaces.Box(-np.inf, np.inf, shape=(self.layout.dim,), dtype=np.float32),
            "action_mask": spaces.Box(0, 1, shape=(N_ACTIONS,), dtype=np.int8),
            "style": spaces.Box(0.0, 1.0, shape=(self.spec.dim,), dtype=np.float32),
        })

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Discrete:
        self._check_agent(agent)
        return spaces.Discrete(N_ACTIONS)

    @functools.cached_property
    def state_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(self.layout.state_dim,), dtype=np.float32)

    def _check_agent(self, agent: str) -> None:
        if agent not in self._agent_team:
            raise ValueError(f"unknown agent {agent!r}; agents of {self.scenario.name}: {', '.join(self.possible_agents)}")

    # ------------------------------------------------------------- styles
    def set_style(self, target: str, style: Mapping[str, float] | np.ndarray) -> None:
        """Give a team (``"team_0"``) or one agent a new style; the next step's rewards and observations use it."""
        vector = self.spec.coerce(style)
        if target in self.teams:
            rows = self._team_slice[self.teams.index(target)]
        elif target in self._agent_team:
            index = self.possible_agents.index(target)
            rows = slice(index, index + 1)
        else:
            raise ValueError(f"unknown style target {target!r}; give one of {', '.join(self.teams + tuple(self.possible_agents))}")
        self._styles[rows] = vector
        self._weights[rows] = self.rewards.weights(self._styles[rows])

    def _asks_for_a_shot(self) -> bool:
        shots = [group for group in self.spec.groups if group.name == "shot_type"]
        return any(self._asks_for(option) for group in shots for option in group.options)

    def _asks_for(self, param: str) -> bool:
        """Whether team_0's style switches the Bool parameter ``param`` on."""
        return bool(self._styles[self._team_slice[0]][0][self.spec.index(param)] >= 0.5)

    def style(self, agent: str) -> np.ndarray:
        self._check_agent(agent)
        return self._styles[self.possible_agents.index(agent)].copy()

    def _apply_style_options(self, options: Mapping[str, Any] | None) -> None:
        options = dict(options or {})
        unknown = set(options) - _KNOWN_OPTIONS
        if unknown:
            warnings.warn(f"{self.scenario.name}.reset ignores unknown options {sorted(unknown)}", stacklevel=3)
        for team in self.teams:
            self.set_style(team, options["style"] if "style" in options else self._generator.sample())
        for target, style in dict(options.get("styles") or {}).items():
            self.set_style(target, style)

    # ------------------------------------------------------------- episode
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self._generator.seed(int(self._rng.integers(2**31)))
        engine_seed = int(self._rng.integers(2**31))
        self._team_side = [0, 1]
        if self.scenario.random_sides and self._rng.random() < 0.5:
            self._team_side = [1, 0]
        # Styles first: the curriculum reads team_0's (the style generator has its own random stream).
        self._apply_style_options(options)
        if self.scenario.random_layout:
            attack = (self._attack_start_share > 0.0 and self._asks_for_a_shot()
                      and self._rng.random() < self._attack_start_share)
            near = (self._pass_start_share > 0.0 and self._asks_for("pass")
                    and self._rng.random() < self._pass_start_share)
            self._plan.layout = random_layout(self.scenario, self._rng, attack=attack, near_teammate=near)
            self.curriculum_start = attack or near
        if options and "opponent_difficulty" in options:
            self._difficulty = self._check_difficulty(options["opponent_difficulty"])
        self._plan.difficulty = self._difficulty

        raw = self._engine.reset(engine_seed)
        self.agents = list(self.possible_agents)
        self._stats = [TeamStats(), TeamStats()]
        self._events.reset()
        views = [team_view(raw, 0), team_view(raw, 1)]
        self._on_ball = [0, 0]
        self._count_on_ball(views)
        self._events.step(views, match_over=False)
        self._views = views
        if self.render_mode is not None:
            self._renderer = FootballRenderer(self.team_side("team_0"), self._render_layout)
            self._renderer.observe(FootballFrame.from_raw(raw, self._engine.steps))
        observations = self._observe(views)
        infos = {agent: {"team": self.teams[self._agent_team[agent]],
                         "side": ("left", "right")[self._team_side[self._agent_team[agent]]]}
                 for agent in self.agents}
        return observations, infos

    def step(self, actions: Mapping[str, int]):
        if not self.agents:
            raise ValueError(f"{self.scenario.name}: the episode is over; call reset() before step()")
        chosen, replaced = self._validate_actions(actions)
        side_actions = list(self._ai_actions)
        for team, side in enumerate(self._team_side[:len(self.teams)]):
            side_actions[side] = chosen[self._team_slice[team]]
        raw = self._engine.step(side_actions[0], side_actions[1])
        views = [team_view(raw, 0), team_view(raw, 1)]
        # A sent-off player leaves its agent controlling nobody (gfootball: controlled player -1), with no
        # observation to give it: the episode ends there for everyone.
        sent_off = [agent for team in range(len(self.teams)) for agent, player in
                    zip(self.possible_agents[self._team_slice[team]], views[self._team_side[team]].controlled)
                    if player < 0]
        if sent_off:
            self._engine.end()
        done = self._engine.done
        self._views = views
        if self._renderer is not None:
            self._renderer.observe(FootballFrame.from_raw(raw, self._engine.steps))
        side_events = self._events.step(views, match_over=done)
        # Stats and events by team (team_1 is tracked even when the built-in AI plays it).
        team_events = [side_events[self._team_side[0]], side_events[self._team_side[1]]]
        for stats, events in zip(self._stats, team_events):
            stats.update(events)
        self._count_on_ball(views)

        # The final observation of a send-off is the last one the agents had.
        observations = self._observe(views) if not sent_off else self._observations
        rewards, infos = {}, {}
        for team_index, team in enumerate(self.teams):
            values = self.rewards.values(team_events[team_index])
            rows = self._team_slice[team_index]
            contributions = self._weights[rows] * values
            totals = contributions.sum(axis=1)
            for offset, agent in enumerate(self.possible_agents[rows]):
                rewards[agent] = float(totals[offset])
                infos[agent] = {
                    "team": team,
                    "reward_terms": dict(zip(self.rewards.names, contributions[offset].tolist())),
                }
        for agent, action in replaced.items():
            infos[agent]["replaced_action"] = action
        for agent in sent_off:
            infos[agent]["sent_off"] = True
        if done:
            metrics = {team: self._stats[i].metrics() for i, team in enumerate(("team_0", "team_1"))}
            for agent in infos:
                infos[agent]["episode_metrics"] = metrics
        terminations = {agent: done for agent in self.agents}
        truncations = {agent: False for agent in self.agents}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _validate_actions(self, actions: Mapping[str, int]) -> tuple[np.ndarray, dict[str, int]]:
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        unknown = [agent for agent in actions if agent not in self._agent_team]
        if unknown:
            raise ValueError(f"actions for unknown agent(s) {unknown}; agents this step: {', '.join(self.agents)}")
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"no action for agent(s) {missing}; every live agent acts each step")
        chosen = np.zeros(len(self.possible_agents), dtype=np.int64)
        replaced: dict[str, int] = {}
        for index, agent in enumerate(self.possible_agents):
            action = actions[agent]
            try:
                value = int(action)
            except (TypeError, ValueError):
                raise ValueError(f"action for {agent} must be an integer in 0..{N_ACTIONS - 1}, got {action!r}") from None
            if value != action or not 0 <= value < N_ACTIONS:
                raise ValueError(f"action for {agent} must be an integer in 0..{N_ACTIONS - 1}, got {action!r}")
            if not self._masks[index, value]:
                if self._invalid_action == "raise":
                    legal = [ACTION_NAMES[a] for a in np.flatnonzero(self._masks[index])]
                    raise ValueError(
                        f"action {value} ({ACTION_NAMES[value]}) is masked for {agent} now; legal: {', '.join(legal)}. "
                        "Sample with the observation's action_mask, or build the env with invalid_action='idle'"
                    )
                replaced[agent] = value
                value = 0
            chosen[index] = value
        return chosen, replaced

    def _count_on_ball(self, views) -> None:
        """The spells on the ball that the episode memory holds (nothing to count in an env without it)."""
        if not self.layout.memory:
            return
        for team_index in range(len(self.teams)):
            view = views[self._team_side[team_index]]
            has_it = view.owner == OWNER_OWN and view.owner_player in view.controlled.tolist()
            self._on_ball[team_index] = self._on_ball[team_index] + 1 if has_it else 0

    def _observe(self, views) -> dict[str, dict[str, np.ndarray]]:
        self._observations = observations = {}
        for team_index in range(len(self.teams)):
            memory = memory_values(self._stats[team_index], self._on_ball[team_index]) if self.layout.memory else None
            features, masks = self._encoder.encode(views[self._team_side[team_index]], memory)
            rows = self._team_slice[team_index]
            self._masks[rows] = masks
            styles = self._styles[rows]
            for offset, agent in enumerate(self.possible_agents[rows]):
                observations[agent] = {"observation": features[offset], "action_mask": masks[offset],
                                       "style": styles[offset].copy()}
        return observations

    # ------------------------------------------------------------- rendering
    def render(self) -> np.ndarray | None:
        """The latest frame as an RGB array (height, width, 3), with ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gymnasium.logger.warn(f"{self.scenario.name}.render() draws nothing: build the env with "
                                  "render_mode='rgb_array'")
            return None
        if self._renderer is None:
            raise ValueError(f"{self.scenario.name}: call reset() before render()")
        self._renderer.caption = (self.render_caption if self.render_caption is not None
                                  else "team_0 " + caption_text(None, self.spec.to_dict(self._styles[0])))
        return self._renderer.render(FootballFrame.from_raw(self._engine.last_observation, self._engine.steps))

    # ------------------------------------------------------------- state
    def state(self) -> np.ndarray:
        return self.team_state("team_0")

    def team_state(self, team: str) -> np.ndarray:
        """The global state from ``team``'s side of the pitch."""
        if team not in ("team_0", "team_1"):
            raise ValueError(f"unknown team {team!r}; give team_0 or team_1")
        return self._encoder.state(self.team_view(team))

    def team_view(self, team: str):
        """The latest observation from ``team``'s side (a :class:`~envs.football.team_view.TeamView`), for scripted players."""
        if team not in ("team_0", "team_1"):
            raise ValueError(f"unknown team {team!r}; give team_0 or team_1")
        return self._views[self._team_side[int(team[-1])]]

    def raw_observation(self) -> dict:
        """The engine's latest raw observation (left team's frame), e.g. for replays; do not modify it."""
        return self._engine.last_observation

    def team_side(self, team: str) -> str:
        """``"left"`` or ``"right"``: where ``team`` plays this episode."""
        if team not in ("team_0", "team_1"):
            raise ValueError(f"unknown team {team!r}; give team_0 or team_1")
        return ("left", "right")[self._team_side[int(team[-1])]]

    def team_stats(self, team: str) -> TeamStats:
        """The running episode record of a team (what the success criteria judge)."""
        if team not in ("team_0", "team_1"):
            raise ValueError(f"unknown team {team!r}; give team_0 or team_1")
        return self._stats[int(team[-1])]

    def close(self) -> None:
        if getattr(self, "_engine", None) is not None:
            self._engine.close()
            self._engine = None
