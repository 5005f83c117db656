"""The example of docs/extending.md: a GRF drill with two styles of its own, in one file and one registry entry.

``grf-run-to-score``: one attacker starts near the ball against one defender and
a goalkeeper, and the drill ends at the first goal or after 200 steps (20 s).
Two meta-behaviours of its own:

* **Tempo** (Float): how fast the attacker carries the ball; its term pays
  sprinting with the ball, weighted by ``tempo`` (0: never, 1: always);
* **Wing** (an option group, Bool ``wing_left`` / ``wing_right``): which side
  channel the attacker keeps to; a term pays each step in that channel.

A goal is paid whatever the style. ``register()`` adds the scenario; tests
call ``envs.scenarios.unregister_scenario(NAME)`` afterwards.
"""

from __future__ import annotations

from typing import Any, Mapping

from envs import scenarios
from envs.football import pitch
from envs.football.metrics import TeamStats
from envs.football.parallel_env import FootballStyleEnv
from envs.football.rewards import RewardTerm, in_area
from envs.football.scenarios import CF, FootballScenario
from envs.styles import OptionGroup, StyleKind, StyleParam, StyleSpec

NAME = "grf-run-to-score"

WING = OptionGroup("wing", "Wing", "which side channel the attacker keeps to", ("wing_left", "wing_right"),
                   ("left channel", "right channel"))
SPEC = StyleSpec(scenario=NAME, version=1, params=(
    StyleParam("tempo", StyleKind.FLOAT, "Tempo", "how fast the attacker carries the ball",
               "never sprint with the ball", "sprint with the ball all the time"),
    StyleParam("wing_left", StyleKind.BOOL, "Wing", "keep to the left channel", "", "left channel"),
    StyleParam("wing_right", StyleKind.BOOL, "Wing", "keep to the right channel", "", "right channel"),
), groups=(WING,))

TERMS = (
    RewardTerm("goal", lambda events: float(events.goals_for), 1.0),
    RewardTerm("tempo", lambda events: float(events.carrier_move == "sprint"), 0.01, "tempo"),
    RewardTerm("wing_left", in_area("mean_y", pitch.area_y, "left"), 0.01, "wing_left"),
    RewardTerm("wing_right", in_area("mean_y", pitch.area_y, "right"), 0.01, "wing_right"),
)

DRILL = FootballScenario(
    name="grf_run_to_score_v0", level="lcmsp_run_to_score", spec_name=NAME, outfield_per_team=1,
    game_duration=200, end_on_score=True, reward_terms=TERMS, random_layout=True,
    both_teams_can_be_agents=False, random_sides=False, roles=(CF,),
)


def make_env(version: int, **kwargs: Any) -> FootballStyleEnv:
    return FootballStyleEnv(DRILL, **kwargs)


def criteria(target: Mapping[str, float], stats: Mapping[str, Any]) -> dict[str, bool]:
    """Tempo at 0 or 1: under / over half of the carried steps sprinted; a wing: mean y in its channel."""
    record = TeamStats(**stats)
    verdicts = {}
    for name, value in target.items():
        if name == "tempo" and value in (0.0, 1.0):
            verdicts[name] = (record.move_ratio("sprint") > 0.5) == (value == 1.0)
        elif name.startswith("wing_") and value == 1.0:
            verdicts[name] = pitch.area_y(record.mean_y) == name.removeprefix("wing_")
    return verdicts


SCENARIO = scenarios.Scenario(
    name=NAME, spec=SPEC, versions=(0,), env_factory=make_env, learner_team="team_0", n_actions=19,
    indicators={
        "tempo": scenarios.Indicator("sprint_ratio", "sprint ratio", "%", 100.0),
        "wing_left": scenarios.Indicator("mean_y", "mean y", response_metric=scenarios.MEETS,
                                         needed=0.5),
        "wing_right": scenarios.Indicator("mean_y", "mean y", response_metric=scenarios.MEETS, needed=0.5),
    },
    **{**scenarios.FOOTBALL_FIELDS, "subject": "a football attacker"}, criteria=criteria,
    description=("The policy plays a Google Research Football drill: one attacker near the ball against a "
                 "defender and a goalkeeper, at most 200 steps (20 seconds), ending at the first goal."),
    max_steps=200,
)


def register() -> scenarios.Scenario:
    return scenarios.register_scenario(SCENARIO, replace=True)
