"""What an episode record measures, and whether it met a target (paper appendix D.1, Tables 3 and 10).

An episode's *stats* are what the environment recorded, kept as plain JSON so a
report can judge them again without rerunning the episode:

* highway: :class:`envs.highway.metrics.EpisodeMetrics` as a dict;
* football: team_0's :class:`envs.football.metrics.TeamStats` as a dict.

:func:`flat_metrics` turns stats into named numbers (the Table 3 / Table 12
metrics), :func:`judge` applies the Table 10 criteria of a target, and
:data:`INDICATORS` names the metric each style parameter is read against
(Table 3, Figure 13).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from envs.styles import get_spec

LOW_LEVEL = ("highway", "grf-single-player", "grf-two-player")
FOOTBALL = ("grf-single-player", "grf-two-player", "grf-5v5")


@dataclass(frozen=True)
class Indicator:
    """The metric a style parameter is read against, and how to show it."""

    metric: str
    """Key of :func:`flat_metrics`."""
    label: str
    unit: str = ""
    scale: float = 1.0
    """Shown value = metric x scale (ratios as percentages)."""


_PERCENT = 100.0
INDICATORS: dict[str, dict[str, Indicator]] = {
    # Table 3.
    "highway": {
        "speed": Indicator("average_speed_mps", "speed value", "m/s"),
        "ttc": Indicator("average_ttc_s", "TTC value", "s"),
        # Completed changes, the Change Lane criterion (envs/highway/metrics.py); Table 3 counts commands.
        "change_lane": Indicator("lane_changes_per_min", "lane changes per minute", "/min"),
        "lane_left": Indicator("share_left", "in left lane ratio", "%", _PERCENT),
        "lane_middle": Indicator("share_middle", "in middle lanes ratio", "%", _PERCENT),
        "lane_right": Indicator("share_right", "in right lane ratio", "%", _PERCENT),
    },
    # The Table 10 inputs of the small scenarios.
    "grf-single-player": {
        **{f"area_x_{a}": Indicator("mean_x", "mean x") for a in ("front", "middle", "back")},
        **{f"area_y_{a}": Indicator("mean_y", "mean y") for a in ("left", "centre", "right")},
        "shot_goal_area": Indicator("goal_area_shots", "goal-area shots"),
        "shot_penalty_area": Indicator("penalty_area_shots", "penalty-area shots"),
        "move_run": Indicator("run_ratio", "run ratio", "%", _PERCENT),
        "move_dribble": Indicator("dribble_ratio", "dribble ratio", "%", _PERCENT),
    },
    "grf-two-player": {
        "hold_ball": Indicator("hold_ball", "hold-ball ratio", "%", _PERCENT),
        "pass": Indicator("passes", "completed passes"),
        **{f"formation_{k}": Indicator("mean_x", "team mean x") for k in ("retreat", "balanced", "press")},
        "shot_goal_area": Indicator("goal_area_shots", "goal-area shots"),
        "shot_penalty_area": Indicator("penalty_area_shots", "penalty-area shots"),
        "move_run": Indicator("run_ratio", "run ratio", "%", _PERCENT),
        "move_dribble": Indicator("dribble_ratio", "dribble ratio", "%", _PERCENT),
    },
    # Table 12 / Figure 13.
    "grf-5v5": {
        "win": Indicator("win", "win rate"),
        "goal": Indicator("score", "goals scored"),
        "lose_goal": Indicator("goals_conceded", "goals conceded"),
        "hold_ball": Indicator("hold_ball", "hold-ball ratio"),
        "get_possession": Indicator("possession_won", "possession won"),
        "formation": Indicator("formation", "formation"),
        "spacing": Indicator("spacing", "spacing"),
        "pass": Indicator("passes", "passes"),
        "shot_goal_area": Indicator("goal_area_shots", "goal-area shots"),
        "shot_penalty_area": Indicator("penalty_area_shots", "penalty-area shots"),
        "move_run": Indicator("run_ratio", "run ratio"),
        "move_dribble": Indicator("dribble_ratio", "dribble ratio"),
        "move_sprint": Indicator("sprint_ratio", "sprint ratio"),
    },
}

# Figure 5's in-game metrics for the tactic comparison, in plotting order.
TACTIC_METRICS: tuple[str, ...] = (
    "win", "draw", "score", "goals_conceded", "shots", "passes", "hold_ball", "spacing", "formation",
)


def indicator(scenario: str, param: str) -> Indicator:
    """The indicator of one style parameter; raises naming the known ones."""
    get_spec(scenario).param(param)  # an unknown parameter names the known ones
    return INDICATORS[scenario][param]


def flat_metrics(scenario: str, stats: Mapping[str, Any]) -> dict[str, float]:
    """An episode's stats as named numbers (booleans as 0/1)."""
    if scenario == "highway":
        return {name: float(value) for name, value in stats.items()}
    if scenario in FOOTBALL:
        return _team_stats(stats).metrics()
    raise ValueError(f"unknown scenario {scenario!r}; choose one of highway, {', '.join(FOOTBALL)}")


def judge(scenario: str, target: Mapping[str, float], stats: Mapping[str, Any]) -> dict[str, bool]:
    """Each targeted meta-behaviour's Table 10 verdict on one episode.

    Highway verdicts include the no-collision precondition (D.1). A target that
    asks for nothing (no Float at an extreme, no option on) cannot be judged.
    """
    if scenario not in LOW_LEVEL:
        raise ValueError(f"{scenario} has no success criteria (paper D.1 judges 5v5 tactics by in-game metrics)")
    if not target:
        raise ValueError("an empty target asks for nothing, so there is nothing to judge")
    if scenario == "highway":
        from envs.highway.metrics import EpisodeMetrics, evaluate_success

        verdicts = evaluate_success(EpisodeMetrics(**stats), target)
    else:
        from envs.football.success import episode_succeeded

        verdicts = episode_succeeded(target, _team_stats(stats))
    if not verdicts:
        raise ValueError(f"target {dict(target)} switches nothing on, so there is nothing to judge")
    return verdicts


def succeeded(scenario: str, target: Mapping[str, float], stats: Mapping[str, Any]) -> bool:
    """D.1: an episode succeeds when every targeted meta-behaviour met its criterion (highway: and no crash)."""
    verdicts = judge(scenario, target, stats)
    if scenario == "highway" and stats["crashed"]:
        return False
    return all(verdicts.values())


def _team_stats(stats: Mapping[str, Any]):
    from envs.football.metrics import TeamStats

    return TeamStats(**stats)
