"""Success criteria of the single- and two-player scenarios (paper appendix D.1, Table 10).

An episode *meets* a Bool style parameter when its record (a
:class:`TeamStats`) passes that parameter's criterion; an instruction's
episode succeeds when it meets every style parameter its target switches on.

| style parameter | criterion on the episode record |
|---|---|
| area_x_front / middle / back | the player's mean x lies in [1/3, 1] / [-1/3, 1/3) / [-1, -1/3) |
| area_y_left / centre / right | the player's mean y lies in [-0.42, -0.14) / [-0.14, 0.14) / [0.14, 0.42] |
| shot_goal_area / shot_penalty_area | a goal was scored and its last shot was taken in that zone |
| move_run / move_dribble | at least 80% of ball-carrying moves were of that kind (and there was one) |
| hold_ball | the team owned the ball in at least 80% of the steps |
| pass | more than 10 completed passes |
| formation_retreat / balanced / press | the outfield mean x lies in the back / middle / front third |

Mean x and y are over all steps, in the team's own frame (attacking +x). The
ranges are ``pitch``'s thirds and channels, whose boundary rule the reward
terms share: an inner boundary belongs to the range on its +x / +y side, so a
mean on the pitch lies in exactly one range.
"""

from __future__ import annotations

from typing import Callable, Mapping

from envs.football import pitch
from envs.football.metrics import TeamStats
from envs.football.rewards import FORMATION_AREAS

MOVE_SHARE = 0.8
HOLD_SHARE = 0.8
MIN_PASSES = 10  # strictly more than this many

Criterion = Callable[[TeamStats], bool]


def _mean_in(attribute: str, area_of: Callable[[float], str | None], area: str) -> Criterion:
    return lambda stats: area_of(getattr(stats, attribute)) == area


def _goal_from(zone: str) -> Criterion:
    return lambda stats: zone in stats.goal_shot_zones


def _moves_of(kind: str) -> Criterion:
    return lambda stats: sum(stats.moves.values()) > 0 and stats.move_ratio(kind) >= MOVE_SHARE


CRITERIA: dict[str, Criterion] = {
    **{f"area_x_{area}": _mean_in("mean_x", pitch.area_x, area) for area in pitch.AREA_X},
    **{f"area_y_{area}": _mean_in("mean_y", pitch.area_y, area) for area in pitch.AREA_Y},
    **{f"formation_{kind}": _mean_in("mean_x", pitch.area_x, area) for kind, area in FORMATION_AREAS.items()},
    "shot_goal_area": _goal_from("goal_area"),
    "shot_penalty_area": _goal_from("penalty_area"),
    "move_run": _moves_of("run"),
    "move_dribble": _moves_of("dribble"),
    "hold_ball": lambda stats: stats.hold_ratio >= HOLD_SHARE,
    "pass": lambda stats: stats.passes > MIN_PASSES,
}


def meets(style_param: str, stats: TeamStats) -> bool:
    """Whether an episode record meets one Bool style parameter's criterion."""
    try:
        criterion = CRITERIA[style_param]
    except KeyError:
        raise ValueError(f"no success criterion for {style_param!r}; known: {', '.join(sorted(CRITERIA))}") from None
    return bool(criterion(stats))


def episode_succeeded(target: Mapping[str, float], stats: TeamStats) -> dict[str, bool]:
    """Each switched-on target parameter's verdict; the episode succeeds when all are True."""
    verdicts = {name: meets(name, stats) for name, value in target.items() if value >= 0.5}
    if not verdicts:
        raise ValueError("the target switches on no style parameter, so there is nothing to judge")
    return verdicts
