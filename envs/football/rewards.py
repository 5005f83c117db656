"""Style-weighted reward terms of the football scenarios (paper Table 5).

Each term turns a team's :class:`StepEvents` into a raw value; its weight is
either fixed (a *basic* term) or the team's style parameter for that
meta-behaviour. Terms that set a *direction* rather than an amount
(formation, spacing) use the *centred* weight ``2 w - 1``: 0 pulls one way, 1
the other, 0.5 is indifferent. Every term is shared by all players of a team
(appendix A.3), and every weighted term goes into ``infos`` by name.

| term | scenarios | raw value per step | scale | weight |
|---|---|---|---|---|
| win | 5v5 | match result at the final step (+1 / 0 / -1) | 1 | w_win |
| goal | all | goals scored | 1 (5v5), 0.1 (small) | w_goal (5v5), basic |
| lose_goal | all | goals conceded | -1 | w_lose_goal (5v5), basic |
| get_possession | all | 5v5: possessions won minus lost; small: won | 0.05 (5v5), 1 (small) | w, basic |
| hold_ball | 5v5, two-player | 1 while the team owns the ball | 0.001 (5v5), 0.01 | w_hold_ball |
| pass | 5v5, two-player | completed passes | 0.02 (5v5), 0.2 | w_pass |
| formation | 5v5 | outfield mean x in own frame, in [-1, 1] | 0.001 | 2 w - 1 |
| spacing | 5v5 | outfield mean pairwise distance minus 0.35 | 0.002 | 2 w - 1 |
| formation_{retreat,balanced,press} | two-player | 1 while the outfield mean x is in the back / middle / front third | 0.01 | w |
| area_x_{back,middle,front} | single-player | 1 while the player's x is in that third | 0.01 | w |
| area_y_{left,centre,right} | single-player | 1 while the player's y is in that channel | 0.01 | w |
| shot_{goal_area,penalty_area} | all | shots from that zone; small scenarios add 5 x a goal whose last shot came from it | 0.1 (5v5), 0.2 | w |
| move_{run,dribble,sprint} | all (sprint: 5v5) | 1 while the team's ball carrier moves that way | 0.001 (5v5), 0.01 | w |

Scales were chosen so that, over a typical episode, each term is worth about
as much as a goal: a 5v5 match lasts 3,000 steps, a small scenario 400.

Thirds and channels follow ``pitch``'s boundary rule (an inner boundary
belongs to the range on its +x / +y side), as do the success criteria.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from envs.football import pitch
from envs.football.events import StepEvents
from envs.styles import StyleSpec

SPACING_REFERENCE = 0.35  # a typical 5v5 outfield spacing in pitch units


@dataclass(frozen=True)
class RewardTerm:
    """A named reward term: ``weight * scale * value(events)``."""

    name: str
    value: Callable[[StepEvents], float]
    scale: float
    style_param: str | None = None  # None: a basic term with weight 1
    centred: bool = False


def in_area(attribute: str, area_of: Callable[[float], str | None], area: str) -> Callable[[StepEvents], float]:
    """1 while the events' ``attribute`` lies in ``area`` (``pitch``'s boundary rule)."""
    return lambda events: float(area_of(getattr(events, attribute)) == area)


def _shot_term(zone: str, goal_bonus: float) -> Callable[[StepEvents], float]:
    def value(events: StepEvents) -> float:
        shot = float(events.shot_zone == zone)
        goal = float(events.goals_for > 0 and events.goal_shot_zone == zone)
        return shot + goal_bonus * goal
    return value


def _move_term(kind: str) -> Callable[[StepEvents], float]:
    return lambda events: float(events.carrier_move == kind)


def _shot_and_move_terms(scale_shot: float, scale_move: float, moves: tuple[str, ...], goal_bonus: float):
    terms = [RewardTerm(f"shot_{zone}", _shot_term(zone, goal_bonus), scale_shot, f"shot_{zone}")
             for zone in ("goal_area", "penalty_area")]
    terms += [RewardTerm(f"move_{kind}", _move_term(kind), scale_move, f"move_{kind}") for kind in moves]
    return terms


_SMALL_BASIC = (
    RewardTerm("goal", lambda e: float(e.goals_for), 0.1),
    RewardTerm("lose_goal", lambda e: float(e.goals_against), -1.0),
    RewardTerm("get_possession", lambda e: float(e.possession_won), 1.0),
)

TERMS_5V5: tuple[RewardTerm, ...] = (
    RewardTerm("win", lambda e: float(e.result) if e.match_over else 0.0, 1.0, "win"),
    RewardTerm("goal", lambda e: float(e.goals_for), 1.0, "goal"),
    RewardTerm("lose_goal", lambda e: float(e.goals_against), -1.0, "lose_goal"),
    RewardTerm("hold_ball", lambda e: float(e.holds_ball), 0.001, "hold_ball"),
    RewardTerm("get_possession", lambda e: float(e.possession_won) - float(e.possession_lost), 0.05,
               "get_possession"),
    RewardTerm("formation", lambda e: e.mean_x, 0.001, "formation", centred=True),
    RewardTerm("spacing", lambda e: e.spacing - SPACING_REFERENCE, 0.002, "spacing", centred=True),
    RewardTerm("pass", lambda e: float(e.pass_completed), 0.02, "pass"),
    *_shot_and_move_terms(0.1, 0.001, ("run", "dribble", "sprint"), goal_bonus=0.0),
)

TERMS_SINGLE_PLAYER: tuple[RewardTerm, ...] = (
    *_SMALL_BASIC,
    *(RewardTerm(f"area_x_{area}", in_area("mean_x", pitch.area_x, area), 0.01, f"area_x_{area}")
      for area in pitch.AREA_X),
    *(RewardTerm(f"area_y_{area}", in_area("mean_y", pitch.area_y, area), 0.01, f"area_y_{area}")
      for area in pitch.AREA_Y),
    *_shot_and_move_terms(0.2, 0.01, ("run", "dribble"), goal_bonus=5.0),
)

FORMATION_AREAS = {"retreat": "back", "balanced": "middle", "press": "front"}

TERMS_TWO_PLAYER: tuple[RewardTerm, ...] = (
    *_SMALL_BASIC,
    RewardTerm("hold_ball", lambda e: float(e.holds_ball), 0.01, "hold_ball"),
    RewardTerm("pass", lambda e: float(e.pass_completed), 0.2, "pass"),
    *(RewardTerm(f"formation_{kind}", in_area("mean_x", pitch.area_x, area), 0.01, f"formation_{kind}")
      for kind, area in FORMATION_AREAS.items()),
    *_shot_and_move_terms(0.2, 0.01, ("run", "dribble"), goal_bonus=5.0),
)


class RewardModel:
    """Weights a scenario's terms by style vectors."""

    def __init__(self, terms: tuple[RewardTerm, ...], spec: StyleSpec) -> None:
        self.terms = terms
        self.names = tuple(term.name for term in terms)
        self._scales = np.array([term.scale for term in terms])
        self._style_index = np.array([spec.index(t.style_param) if t.style_param else -1 for t in terms])
        self._centred = np.array([t.centred for t in terms])
        missing = set(spec.names) - {t.style_param for t in terms}
        if missing:
            raise ValueError(f"style parameters without a reward term: {sorted(missing)}")

    def weights(self, styles: np.ndarray) -> np.ndarray:
        """(agents, terms) weights times scales for style vectors of shape (agents, style_dim)."""
        styles = np.atleast_2d(styles).astype(np.float64)
        weights = np.ones((styles.shape[0], len(self.terms)))
        styled = self._style_index >= 0
        picked = styles[:, self._style_index[styled]]
        weights[:, styled] = np.where(self._centred[styled], 2.0 * picked - 1.0, picked)
        return weights * self._scales

    def values(self, events: StepEvents) -> np.ndarray:
        return np.array([term.value(events) for term in self.terms])
