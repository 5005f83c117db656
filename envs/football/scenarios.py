"""The football scenarios: what the engine builds and how the env is configured.

* ``grf_5v5_v0`` (paper section 5.3, A.1): five a side, the four outfield
  players of each team controllable, goalkeepers on the built-in AI, 3,000
  steps, full rules, a fixed kick-off formation (the left team kicks off).
* ``grf_single_player_v1`` / ``grf_two_player_v1`` / ``grf_5v5_v1``: the same
  with the reward terms of :mod:`envs.football.rewards_v1`.
* ``grf_single_player_v2`` / ``grf_two_player_v2``: v1 with the reward terms of
  :mod:`envs.football.rewards_v2` (a shot from the penalty area costs no style term).
* ``grf_single_player_v3``: v2 with the reward terms of :mod:`envs.football.rewards_v3`
  (the approach to the asked shot zone shaped ten times as strongly).
* ``grf_single_player_v4`` / ``grf_two_player_v3`` / ``grf_5v5_v2``: the v1 envs
  whose features end with the team's episode so far (``episode_memory``,
  :func:`envs.football.metrics.memory_values`): the mean position, the
  hold and move-kind shares the criteria judge, and the steps on the ball.
* ``grf_5v5_v3``: ``grf_5v5_v1`` whose features end with each teammate's pass
  lane (``pass_lanes``, :meth:`envs.football.features.FeatureEncoder.pass_lanes`):
  how clear the line to it is and whether the 5v5 teacher could pass to it.
* ``grf_two_player_v4``: ``grf_two_player_v3`` (the episode memory) whose
  features also end with the pass lanes, open where the two-player teacher
  may pass (its ``TeamSettings.pass_range`` and ``lane_clearance``).
* ``grf_single_player_v0`` / ``grf_two_player_v0`` (A.1): one or two of our
  outfield players against as many opponents and two goalkeepers, at most 400
  steps, ending at the first goal. Each episode draws a layout from its seed:
  the ball anywhere on the pitch (``BALL_X``, ``BALL_Y``), our first player
  within ``NEAR_BALL`` of it, the other outfield players anywhere
  (``FIELD_X``, ``FIELD_Y``), each goalkeeper inside its own penalty area.

Engine coordinates are absolute (the left team attacks +x); gfootball's
builder mirrors the right team's positions, so they are given in the right
team's own frame.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from envs.football.engine import register_scenario
from envs.football.features import LANE_CLEARANCE, PASS_RANGE, TWO_PLAYER_LANE_CLEARANCE, TWO_PLAYER_PASS_RANGE
from envs.football.rewards import TERMS_5V5, TERMS_SINGLE_PLAYER, TERMS_TWO_PLAYER, RewardTerm
from envs.football.rewards_v1 import TERMS_5V5_V1, TERMS_SINGLE_PLAYER_V1, TERMS_TWO_PLAYER_V1
from envs.football.rewards_v2 import TERMS_SINGLE_PLAYER_V2, TERMS_TWO_PLAYER_V2
from envs.football.rewards_v3 import TERMS_SINGLE_PLAYER_V3

# gfootball role ids
GK, CB, LB, CM, AM, CF = 0, 1, 2, 5, 8, 9
RM = 7

BALL_X, BALL_Y = (-0.8, 0.8), (-0.36, 0.36)
ATTACK_BALL_X = (0.4, 0.8)  # the ball's x in a curriculum start (the env's attack_start_share)
FIELD_X, FIELD_Y = (-0.9, 0.9), (-0.38, 0.38)
NEAR_BALL = (0.01, 0.03)  # distance of our first player from the ball, pitch units
NEAR_TEAMMATE = (0.1, 0.25)  # our other players' distance from the first in a curriculum start (pass_start_share)
KEEPER_X, KEEPER_Y = (-1.0, -0.9), (-0.1, 0.1)  # inside the own goal area, own frame


@dataclass(frozen=True)
class Layout:
    """Where everybody starts, in absolute engine coordinates (goalkeepers first)."""

    ball: tuple[float, float]
    left: tuple[tuple[float, float, int], ...]  # (x, y, role)
    right: tuple[tuple[float, float, int], ...]


@dataclass(frozen=True)
class FootballScenario:
    """Everything that differs between the football scenarios."""

    name: str  # the versioned env name
    level: str  # the engine level registered for it
    spec_name: str  # its style specification (envs.styles)
    outfield_per_team: int
    game_duration: int
    end_on_score: bool
    reward_terms: tuple[RewardTerm, ...]
    random_layout: bool
    both_teams_can_be_agents: bool
    random_sides: bool
    roles: tuple[int, ...] = field(default=(CF,))  # outfield roles of a team, in slot order
    memory_features: bool = False  # the features end with the team's episode so far (metrics.memory_values)
    pass_lane_features: bool = False  # ...and then with each teammate's pass lane (features.FeatureEncoder.pass_lanes)
    pass_range: tuple[float, float] = PASS_RANGE  # a lane is open to a teammate this far away...
    lane_clearance: float = LANE_CLEARANCE  # ...with no opponent this near the line

    @property
    def players_per_team(self) -> int:
        return self.outfield_per_team + 1


FIVE_V_FIVE = FootballScenario(
    name="grf_5v5_v0", level="lcmsp_5v5", spec_name="grf-5v5", outfield_per_team=4, game_duration=3000,
    end_on_score=False, reward_terms=TERMS_5V5, random_layout=False, both_teams_can_be_agents=True,
    random_sides=True, roles=(RM, CF, LB, CB),
)
SINGLE_PLAYER = FootballScenario(
    name="grf_single_player_v0", level="lcmsp_single_player", spec_name="grf-single-player", outfield_per_team=1,
    game_duration=400, end_on_score=True, reward_terms=TERMS_SINGLE_PLAYER, random_layout=True,
    both_teams_can_be_agents=False, random_sides=False, roles=(CF,),
)
TWO_PLAYER = FootballScenario(
    name="grf_two_player_v0", level="lcmsp_two_player", spec_name="grf-two-player", outfield_per_team=2,
    game_duration=400, end_on_score=True, reward_terms=TERMS_TWO_PLAYER, random_layout=True,
    both_teams_can_be_agents=False, random_sides=False, roles=(CF, CM),
)

SINGLE_PLAYER_V1 = dataclasses.replace(SINGLE_PLAYER, name="grf_single_player_v1", level="lcmsp_single_player_v1",
                                       reward_terms=TERMS_SINGLE_PLAYER_V1)
TWO_PLAYER_V1 = dataclasses.replace(TWO_PLAYER, name="grf_two_player_v1", level="lcmsp_two_player_v1",
                                    reward_terms=TERMS_TWO_PLAYER_V1)
SINGLE_PLAYER_V2 = dataclasses.replace(SINGLE_PLAYER, name="grf_single_player_v2", level="lcmsp_single_player_v2",
                                       reward_terms=TERMS_SINGLE_PLAYER_V2)
SINGLE_PLAYER_V3 = dataclasses.replace(SINGLE_PLAYER, name="grf_single_player_v3", level="lcmsp_single_player_v3",
                                       reward_terms=TERMS_SINGLE_PLAYER_V3)
TWO_PLAYER_V2 = dataclasses.replace(TWO_PLAYER, name="grf_two_player_v2", level="lcmsp_two_player_v2",
                                    reward_terms=TERMS_TWO_PLAYER_V2)
FIVE_V_FIVE_V1 = dataclasses.replace(FIVE_V_FIVE, name="grf_5v5_v1", level="lcmsp_5v5_v1", reward_terms=TERMS_5V5_V1)
# The v1 envs with the episode memory in the features (the rewards and the simulation are v1's).
SINGLE_PLAYER_V4 = dataclasses.replace(SINGLE_PLAYER_V1, name="grf_single_player_v4", level="lcmsp_single_player_v4",
                                       memory_features=True)
TWO_PLAYER_V3 = dataclasses.replace(TWO_PLAYER_V1, name="grf_two_player_v3", level="lcmsp_two_player_v3",
                                    memory_features=True)
FIVE_V_FIVE_V2 = dataclasses.replace(FIVE_V_FIVE_V1, name="grf_5v5_v2", level="lcmsp_5v5_v2", memory_features=True)
# The 5v5 v1 env with each teammate's pass lane in the features (the rewards and the simulation are v1's).
FIVE_V_FIVE_V3 = dataclasses.replace(FIVE_V_FIVE_V1, name="grf_5v5_v3", level="lcmsp_5v5_v3", pass_lane_features=True)
# The two-player memory env with the pass lanes too, open by the two-player teacher's margins (TeamSettings).
TWO_PLAYER_V4 = dataclasses.replace(TWO_PLAYER_V3, name="grf_two_player_v4", level="lcmsp_two_player_v4",
                                    pass_lane_features=True, pass_range=TWO_PLAYER_PASS_RANGE,
                                    lane_clearance=TWO_PLAYER_LANE_CLEARANCE)

# The kick-off formation of the 5v5 scenario, own frame: (x, y) of RM, CF, LB, CB.
KICK_OFF_TEAM = ((0.0, 0.02), (0.0, -0.02), (-0.1, -0.1), (-0.1, 0.1))
DEFENDING_TEAM = ((-0.04, 0.04), (-0.04, -0.04), (-0.1, -0.1), (-0.1, 0.1))


def fixed_layout(scenario: FootballScenario) -> Layout:
    """The 5v5 kick-off: the left team kicks off."""
    left = ((-1.0, 0.0, GK),) + tuple((x, y, role) for (x, y), role in zip(KICK_OFF_TEAM, scenario.roles))
    right = ((1.0, 0.0, GK),) + tuple((-x, -y, role) for (x, y), role in zip(DEFENDING_TEAM, scenario.roles))
    return Layout(ball=(0.0, 0.0), left=left, right=right)


def random_layout(scenario: FootballScenario, rng: np.random.Generator, attack: bool = False,
                  near_teammate: bool = False) -> Layout:
    """A start drawn from ``rng`` by the rules in the module docstring (our team on the left).

    Two curriculum starts: ``attack`` draws the ball's x from ``ATTACK_BALL_X``, and ``near_teammate``
    puts our other outfield players within ``NEAR_TEAMMATE`` of the first (a short pass away) instead of
    anywhere on the pitch. Without either the draws are the paper's starts."""
    ball = (float(rng.uniform(*(ATTACK_BALL_X if attack else BALL_X))), float(rng.uniform(*BALL_Y)))
    angle = rng.uniform(0.0, 2.0 * np.pi)
    radius = rng.uniform(*NEAR_BALL)
    first = (float(np.clip(ball[0] + radius * np.cos(angle), -1.0, 1.0)),
             float(np.clip(ball[1] + radius * np.sin(angle), -0.42, 0.42)))

    def keeper(sign: float) -> tuple[float, float, int]:
        return (sign * float(rng.uniform(*KEEPER_X)), sign * float(rng.uniform(*KEEPER_Y)), GK)

    def field_player(role: int) -> tuple[float, float, int]:
        return (float(rng.uniform(*FIELD_X)), float(rng.uniform(*FIELD_Y)), role)

    def teammate(role: int) -> tuple[float, float, int]:
        angle, radius = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(*NEAR_TEAMMATE)
        return (float(np.clip(first[0] + radius * np.cos(angle), *FIELD_X)),
                float(np.clip(first[1] + radius * np.sin(angle), *FIELD_Y)), role)

    left = [keeper(1.0), (*first, scenario.roles[0])]
    left += [(teammate if near_teammate else field_player)(role) for role in scenario.roles[1:]]
    right = [keeper(-1.0)] + [field_player(CB) for _ in scenario.roles]
    return Layout(ball=ball, left=tuple(left), right=tuple(right))


class _EpisodePlan:
    """What the next engine reset builds; set by the env just before it resets the engine."""

    def __init__(self, scenario: FootballScenario) -> None:
        self.scenario = scenario
        self.layout = fixed_layout(scenario) if not scenario.random_layout else None
        self.difficulty = 0.05

    def build(self, builder) -> None:
        import gfootball_engine as libgame

        config = builder.config()
        config.game_duration = self.scenario.game_duration
        config.end_episode_on_score = self.scenario.end_on_score
        config.left_team_difficulty = config.right_team_difficulty = self.difficulty
        config.deterministic = False
        layout = self.layout
        if layout is None:  # before the first reset chose one
            layout = random_layout(self.scenario, np.random.default_rng(0))
        builder.SetBallPosition(*layout.ball)
        for team, players, sign in ((libgame.e_Team.e_Left, layout.left, 1.0),
                                    (libgame.e_Team.e_Right, layout.right, -1.0)):
            builder.SetTeam(team)
            for index, (x, y, role) in enumerate(players):
                builder.AddPlayer(sign * x, sign * y, libgame.e_PlayerRole(role), controllable=index > 0)


_PLANS: dict[str, _EpisodePlan] = {}


def episode_plan(scenario: FootballScenario) -> _EpisodePlan:
    """The scenario's plan, registering its engine level on first use."""
    plan = _PLANS.get(scenario.level)
    if plan is None:
        plan = _PLANS[scenario.level] = _EpisodePlan(scenario)
        register_scenario(scenario.level, plan.build)
    return plan
