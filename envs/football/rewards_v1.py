"""Reward terms of the v1 football envs: every asked behaviour pays.

``grf_single_player_v1`` and ``grf_two_player_v1`` first (the table below), then
``grf_5v5_v1`` (:data:`TERMS_5V5_V1`, the second table).

The v0 terms (:mod:`envs.football.rewards`) made the asked behaviour unprofitable in four
ways (docs/results.md): a goal ends the episode and with it every per-step style term, so
holding the ball beat scoring; a possession won paid +1 with no cost for losing it, worth
100 steps of a style term; hold and move stopped paying while the team's own pass was in
flight; and the area and formation terms paid nothing until the line was crossed. v1:

| term | value per step | scale | weight |
|---|---|---|---|
| goal, lose_goal | as v0 (goals scored, conceded) | 0.1, -1 | basic |
| get_possession | possessions won minus possessions lost | 0.1 | basic |
| hold_ball (two-player) | 1 while the team touched the ball last (its pass in flight included) | 0.01 | w |
| pass (two-player) | completed passes | 0.3 | w |
| area_x_*, area_y_*, formation_* | 1 while the mean position is in the area, as v0 | 0.01 | w |
| shaping_x_*, shaping_y_*, shaping_formation_* | ``γ Φ(s') − Φ(s)``, ``Φ = −d`` with ``d`` the distance of the mean position from the area over the pitch's length (x) or width (y); ``Φ = 0`` once the episode ends | 1 | w |
| shot_goal_area, shot_penalty_area | a shot from the zone, plus on a goal whose last shot came from it ``(R · steps left + M) / scale`` | 0.2 | w |
| move_run, move_dribble | 1 while the carrier moves that way, or while the team's own ball is in flight after it did | 0.01 | w |

``R`` is the most the per-step terms can pay together in a step (one option of each per-step
group, :func:`max_step_reward`) and ``M = 1`` a margin, so a goal from the asked zone is worth
more than holding the ball, in the asked style, for the rest of the episode. The shaping terms
are potential-based (Ng, Harada and Russell, 1999), so they guide toward the asked area without
changing which policy is optimal; ``γ = SHAPING_GAMMA`` is the recipe's discount.

``grf_5v5_v1``, whose match lasts 3,000 steps:

| term | value per step | scale | weight |
|---|---|---|---|
| win | change of sign(goals for − goals against): +1 when the team goes ahead, −1 when it falls from ahead to level, ...; sums to the match result (+1, 0, −1) | 1 | w |
| goal, lose_goal | goals scored, conceded | 1, −1 | w |
| shot_on_target | a shot detected toward the goal (any zone) | 0.1 | goal's w |
| shot_goal_area, shot_penalty_area | a shot from the zone | 0.1 | w |
| hold_ball | 1 while the team touched the ball last | 1 / 3000 | w |
| get_possession | possessions won minus lost | 1 / 50 | w |
| formation | mean x of the outfield (−1 own goal line, +1 the opponent's) | 1 / 3000 | 2w − 1 |
| spacing | spacing − 0.35 | 1 / (3000 · 0.3) | 2w − 1 |
| pass | completed passes | 1 / 100 | w |
| move_run, move_dribble, move_sprint | 1 while the carrier moves that way | 1 / 3000 | w |

The v0 win term paid only at the final step, worth ``0.99 ** 3000`` of itself at kick-off; v1 pays it
as the lead changes, and it still sums to the match result. Every style term's scale is chosen so that
its largest plausible total over a match is about 1, one goal: a term paid at most 1 every step gets
1 / 3,000, passes 1 / 100 (:data:`PASSES_PER_MATCH`), possession changes 1 / 50, spacing's deviation
1 / (3,000 x 0.3). So no style drowns another, and none outweighs scoring.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from envs.football import pitch
from envs.football.events import StepEvents
from envs.football.rewards import FORMATION_AREAS, SPACING_REFERENCE, RewardTerm, in_area

SHAPING_GAMMA = 0.995
"""γ of the shaping terms; the v1 training recipe uses the same discount."""
GOAL_MARGIN = 1.0
"""``M``: what a goal from the asked zone is worth beyond the rest of the episode's per-step style reward."""
PER_STEP_SCALE = 0.01
"""Scale of every per-step style term (areas, formation, hold, move)."""
PITCH_LENGTH, PITCH_WIDTH = 2.0, 0.84  # x in [-1, 1], y in [-0.42, 0.42]
# Where each area lies, for the shaping terms' distances (the in-area terms use pitch.area_x / area_y).
X_BOUNDS = {"back": (-1.0, -pitch.THIRD_X), "middle": (-pitch.THIRD_X, pitch.THIRD_X), "front": (pitch.THIRD_X, 1.0)}
Y_BOUNDS = {"left": (-0.42, -pitch.CHANNEL_Y), "centre": (-pitch.CHANNEL_Y, pitch.CHANNEL_Y),
            "right": (pitch.CHANNEL_Y, 0.42)}


def _distance(value: float, bounds: tuple[float, float]) -> float:
    low, high = bounds
    return max(low - value, 0.0, value - high)


def potential_shaping(potential: Callable[[float, float], float]) -> Callable[[StepEvents], float]:
    """``γ Φ(s') − Φ(s)`` for a potential of the outfield mean position (x, y); ``Φ = 0`` once the episode ends."""
    def value(events: StepEvents) -> float:
        before = potential(events.prev_mean_x, events.prev_mean_y)
        after = 0.0 if events.match_over else potential(events.mean_x, events.mean_y)
        return SHAPING_GAMMA * after - before
    return value


def _shaping(axis: str, bounds: tuple[float, float], span: float) -> Callable[[StepEvents], float]:
    if axis == "x":
        return potential_shaping(lambda x, y: -_distance(x, bounds) / span)
    return potential_shaping(lambda x, y: -_distance(y, bounds) / span)


def _area_terms(prefix: str, axis: str, areas: dict[str, str]) -> list[RewardTerm]:
    """The in-area term (as v0) and the shaping term of each option; ``areas``: option -> pitch area."""
    bounds, locate, span = ((X_BOUNDS, pitch.area_x, PITCH_LENGTH) if axis == "x" else
                            (Y_BOUNDS, pitch.area_y, PITCH_WIDTH))
    terms = []
    for option, area in areas.items():
        param = f"{prefix}_{option}"
        terms.append(RewardTerm(param, in_area(f"mean_{axis}", locate, area), PER_STEP_SCALE, param))
        terms.append(RewardTerm(f"shaping_{prefix.replace('area_', '')}_{option}", _shaping(axis, bounds[area], span),
                                1.0, param))
    return terms


def max_step_reward(groups_paid_per_step: int) -> float:
    """``R``: one per-step option of each group at its scale (each group pays at most one option a step)."""
    return groups_paid_per_step * PER_STEP_SCALE


def _shot_term(zone: str, scale: float, step_reward: float) -> RewardTerm:
    def value(events: StepEvents) -> float:
        shot = float(events.shot_zone == zone)
        scored = events.goals_for > 0 and events.goal_shot_zone == zone
        bonus = (step_reward * events.steps_left + GOAL_MARGIN) / scale if scored else 0.0
        return shot + bonus
    return RewardTerm(f"shot_{zone}", value, scale, f"shot_{zone}")


def _move_term(kind: str) -> RewardTerm:
    return RewardTerm(f"move_{kind}", lambda e: float(e.carrier_move == kind or e.flight_move == kind),
                      PER_STEP_SCALE, f"move_{kind}")


_BASIC = (
    RewardTerm("goal", lambda e: float(e.goals_for), 0.1),
    RewardTerm("lose_goal", lambda e: float(e.goals_against), -1.0),
    RewardTerm("get_possession", lambda e: float(e.possession_won) - float(e.possession_lost), 0.1),
)
_SHOT_SCALE = 0.2

# Single-player: area x, area y and move type pay per step.
TERMS_SINGLE_PLAYER_V1: tuple[RewardTerm, ...] = (
    *_BASIC,
    *_area_terms("area_x", "x", {area: area for area in pitch.AREA_X}),
    *_area_terms("area_y", "y", {area: area for area in pitch.AREA_Y}),
    *(_shot_term(zone, _SHOT_SCALE, max_step_reward(3)) for zone in ("goal_area", "penalty_area")),
    *(_move_term(kind) for kind in ("run", "dribble")),
)

# Two-player: hold ball, formation and move type pay per step.
TERMS_TWO_PLAYER_V1: tuple[RewardTerm, ...] = (
    *_BASIC,
    RewardTerm("hold_ball", lambda e: float(e.in_possession), PER_STEP_SCALE, "hold_ball"),
    RewardTerm("pass", lambda e: float(e.pass_completed), 0.3, "pass"),
    *_area_terms("formation", "x", FORMATION_AREAS),
    *(_shot_term(zone, _SHOT_SCALE, max_step_reward(3)) for zone in ("goal_area", "penalty_area")),
    *(_move_term(kind) for kind in ("run", "dribble")),
)


# ----------------------------------------------------------------------------------------------------- 5v5
MATCH_STEPS = 3000
"""Steps of a 5v5 match (``FIVE_V_FIVE.game_duration``): the per-step scales below are per match."""
PASSES_PER_MATCH = 100.0
"""About how many completed passes a passing team makes in a match (the paper's spacing-0 team: 163)."""
POSSESSION_CHANGES_PER_MATCH = 50.0
"""About how many times the ball changes team in a match."""
SPACING_SPAN = 0.3
"""How far a team's spacing strays from ``SPACING_REFERENCE`` at most, in pitch units."""


def _margin_sign_change(events: StepEvents) -> float:
    before = events.score_margin - events.goals_for + events.goals_against
    return float(np.sign(events.score_margin) - np.sign(before))


TERMS_5V5_V1: tuple[RewardTerm, ...] = (
    RewardTerm("win", _margin_sign_change, 1.0, "win"),
    RewardTerm("goal", lambda e: float(e.goals_for), 1.0, "goal"),
    RewardTerm("lose_goal", lambda e: float(e.goals_against), -1.0, "lose_goal"),
    RewardTerm("shot_on_target", lambda e: float(e.shot_zone is not None), 0.1, "goal"),
    RewardTerm("hold_ball", lambda e: float(e.in_possession), 1.0 / MATCH_STEPS, "hold_ball"),
    RewardTerm("get_possession", lambda e: float(e.possession_won) - float(e.possession_lost),
               1.0 / POSSESSION_CHANGES_PER_MATCH, "get_possession"),
    RewardTerm("formation", lambda e: e.mean_x, 1.0 / MATCH_STEPS, "formation", centred=True),
    RewardTerm("spacing", lambda e: e.spacing - SPACING_REFERENCE, 1.0 / (MATCH_STEPS * SPACING_SPAN), "spacing",
               centred=True),
    RewardTerm("pass", lambda e: float(e.pass_completed), 1.0 / PASSES_PER_MATCH, "pass"),
    *(RewardTerm(f"shot_{zone}", (lambda zone: lambda e: float(e.shot_zone == zone))(zone), 0.1, f"shot_{zone}")
      for zone in ("goal_area", "penalty_area")),
    *(RewardTerm(f"move_{kind}", (lambda kind: lambda e: float(e.carrier_move == kind))(kind), 1.0 / MATCH_STEPS,
                 f"move_{kind}") for kind in ("run", "dribble", "sprint")),
)
"""``grf_5v5_v1``'s terms (the second table of the module docstring)."""

