"""Reward terms of ``grf_single_player_v2`` and ``grf_two_player_v2``: a shot from the asked zone pays.

v1 (:mod:`envs.football.rewards_v1`) paid a goal from the asked zone more than holding the ball for the
rest of the episode, yet both v1 runs stopped shooting (docs/results.md): shots per training episode fell
from 0.35-0.48 to 0.08-0.12 within 150 updates, under either advantage normalisation. While a policy
scores rarely, a shot is a loss on average. A missed shot hands the ball to the keeper, which costs the
possession term and stops the move term until the ball is won back, and nothing pulls the carrier toward
the zone before it can shoot. v2 keeps every v1 term and changes these:

| term | value per step | scale | weight |
|---|---|---|---|
| get_possession | possessions won minus lost, not counting a possession lost to the team's own shot (before it touched the ball again), nor the next one won back | 0.1 | basic |
| move_run, move_dribble | as v1, and after a shot from the penalty area (the goal area included) at the move the carrier used before it, until the team owns the ball again | 0.01 | w |
| shot_goal_area, shot_penalty_area | 1 for a shot from the zone; the episode's first from the zone adds ``R · steps left / scale`` | 0.2 | w |
| scored_goal_area, scored_penalty_area (new) | on a goal, ``R · steps left``, and ``M`` more when its last shot came from the zone | 1 | the shot style's w |
| approach_goal_area, approach_penalty_area (new) | ``γ Φ(s') − Φ(s)``, ``Φ = −d`` with ``d`` the distance of the outfield mean position from the zone's rectangle over the pitch's length; ``Φ = 0`` once the episode ends | 1 | the shot style's w |

So a shot from the penalty area costs no style term. The episode's first shot from the asked zone pays
what holding the asked styles for the rest of the episode could (``R · steps left``) and 0.2, so taking
it beats keeping the ball even while the policy cannot score yet; later shots from the zone pay 0.2, so
missing and shooting again cannot be farmed. While a shot style is asked, a goal pays the rest of the
episode's per-step reward, so ending the episode by scoring never costs the style terms (in v1 a goal
from elsewhere did, which taught a policy that was still learning where to shoot not to score at all),
and one from the asked zone pays a margin on top, so it beats a goal from elsewhere and a miss. The approach terms
are potential-based (Ng, Harada and Russell, 1999): they guide the player to the zone without changing
which policy is optimal.
"""

from __future__ import annotations

import math

from envs.football import pitch
from envs.football.events import StepEvents
from envs.football.rewards import FORMATION_AREAS, RewardTerm
from envs.football.rewards_v1 import (_BASIC, _SHOT_SCALE, GOAL_MARGIN, PER_STEP_SCALE, PITCH_LENGTH, SHAPING_GAMMA,
                                      _area_terms, max_step_reward)

# Each shot zone's rectangle for the approach terms: (x from which it starts, half its width).
ZONE_RECTANGLES = {"goal_area": (pitch.GOAL_AREA_X, pitch.GOAL_AREA_HALF_WIDTH),
                   "penalty_area": (pitch.PENALTY_AREA_X, pitch.PENALTY_AREA_HALF_WIDTH)}


def zone_distance(x: float, y: float, zone: str) -> float:
    """Distance from (x, y) to the shot zone's rectangle, in pitch units (0 inside it)."""
    start, half_width = ZONE_RECTANGLES[zone]
    return math.hypot(max(start - x, 0.0), max(abs(y) - half_width, 0.0))


def _approach_term(zone: str) -> RewardTerm:
    def value(events: StepEvents) -> float:
        before = -zone_distance(events.prev_mean_x, events.prev_mean_y, zone) / PITCH_LENGTH
        after = 0.0 if events.match_over else -zone_distance(events.mean_x, events.mean_y, zone) / PITCH_LENGTH
        return SHAPING_GAMMA * after - before
    return RewardTerm(f"approach_{zone}", value, 1.0, f"shot_{zone}")


def _shot_terms(zone: str, step_reward: float) -> tuple[RewardTerm, RewardTerm]:
    """A shot from the zone (the episode's first also paid the rest of the episode's per-step reward), and
    the goal bonus (the rest of the episode's per-step reward, and the margin when its last shot came from
    the zone), as two terms."""
    def shot(events: StepEvents) -> float:
        if events.shot_zone != zone:
            return 0.0
        return 1.0 + (step_reward * events.steps_left / _SHOT_SCALE if events.first_zone_shot else 0.0)

    def scored(events: StepEvents) -> float:
        if events.goals_for <= 0:
            return 0.0
        return step_reward * events.steps_left + (GOAL_MARGIN if events.goal_shot_zone == zone else 0.0)
    return (RewardTerm(f"shot_{zone}", shot, _SHOT_SCALE, f"shot_{zone}"),
            RewardTerm(f"scored_{zone}", scored, 1.0, f"shot_{zone}"))


def _possession(events: StepEvents) -> float:
    won = events.possession_won and not events.possession_won_after_shot
    lost = events.possession_lost and not events.possession_lost_to_shot
    return float(won) - float(lost)


def _move_term(kind: str) -> RewardTerm:
    return RewardTerm(f"move_{kind}", lambda e: float(kind in (e.carrier_move, e.flight_move, e.shot_move)),
                      PER_STEP_SCALE, f"move_{kind}")


_BASIC_V2 = tuple(RewardTerm("get_possession", _possession, term.scale) if term.name == "get_possession" else term
                  for term in _BASIC)
_SHOTS = tuple(term for zone in ("goal_area", "penalty_area")
               for term in (*_shot_terms(zone, max_step_reward(3)), _approach_term(zone)))
_MOVES = tuple(_move_term(kind) for kind in ("run", "dribble"))

TERMS_SINGLE_PLAYER_V2: tuple[RewardTerm, ...] = (
    *_BASIC_V2,
    *_area_terms("area_x", "x", {area: area for area in pitch.AREA_X}),
    *_area_terms("area_y", "y", {area: area for area in pitch.AREA_Y}),
    *_SHOTS,
    *_MOVES,
)
"""``grf_single_player_v2``'s terms: v1's, with the changes of the module docstring."""

TERMS_TWO_PLAYER_V2: tuple[RewardTerm, ...] = (
    *_BASIC_V2,
    RewardTerm("hold_ball", lambda e: float(e.in_possession), PER_STEP_SCALE, "hold_ball"),
    RewardTerm("pass", lambda e: float(e.pass_completed), 0.3, "pass"),
    *_area_terms("formation", "x", FORMATION_AREAS),
    *_SHOTS,
    *_MOVES,
)
"""``grf_two_player_v2``'s terms: v1's, with the changes of the module docstring."""
