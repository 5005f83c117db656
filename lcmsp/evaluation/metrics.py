"""What an episode record measures, and whether it met a target (paper appendix D.1, Tables 3 and 10).

An episode's *stats* are what the environment recorded, kept as plain JSON so a
report can judge them again without rerunning the episode:

* highway: :class:`envs.highway.metrics.EpisodeMetrics` as a dict;
* football: team_0's :class:`envs.football.metrics.TeamStats` as a dict.

:func:`flat_metrics` turns stats into named numbers (the Table 3 / Table 12
metrics), :func:`judge` applies the Table 10 criteria of a target, and
:func:`indicator` names the metric each style parameter is read against
(Table 3, Figure 13). Each is the scenario's own (:class:`envs.scenarios.Scenario`).
"""

from __future__ import annotations

from typing import Any, Mapping

from envs.scenarios import Indicator, get_scenario  # noqa: F401  (Indicator is part of this module's interface)

# Figure 5's in-game metrics for the tactic comparison, in plotting order.
TACTIC_METRICS: tuple[str, ...] = (
    "win", "draw", "score", "goals_conceded", "shots", "passes", "hold_ball", "spacing", "formation",
)


def indicator(scenario: str, param: str) -> Indicator:
    """The indicator of one style parameter; raises naming the known ones."""
    return get_scenario(scenario).indicator(param)


def flat_metrics(scenario: str, stats: Mapping[str, Any]) -> dict[str, float]:
    """An episode's stats as named numbers (booleans as 0/1)."""
    return get_scenario(scenario).metrics(stats)


def judge(scenario: str, target: Mapping[str, float], stats: Mapping[str, Any]) -> dict[str, bool]:
    """Each targeted meta-behaviour's Table 10 verdict on one episode.

    A target that asks for nothing (no Float at an extreme, no option on) cannot be judged.
    """
    return get_scenario(scenario).judge(target, stats)


def succeeded(scenario: str, target: Mapping[str, float], stats: Mapping[str, Any]) -> bool:
    """D.1: an episode succeeds when every targeted meta-behaviour met its criterion (highway: and no crash)."""
    return get_scenario(scenario).succeeded(target, stats)
