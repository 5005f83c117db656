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
from envs.football.rewards import RewardTerm
from envs.football.rewards_v1 import (_SHOT_SCALE, GOAL_MARGIN, PER_STEP_SCALE, PITCH_LENGTH, TERMS_SINGLE_PLAYER_V1,
                                      TERMS_TWO_PLAYER_V1, max_step_reward, potential_shaping)

# Each shot zone's rectangle for the approach terms: (x from which it starts, half its width).
ZONE_RECTANGLES = {"goal_area": (pitch.GOAL_AREA_X, pitch.GOAL_AREA_HALF_WIDTH),
                   "penalty_area": (pitch.PENALTY_AREA_X, pitch.PENALTY_AREA_HALF_WIDTH)}


def zone_distance(x: float, y: float, zone: str) -> float:
    """Distance from (x, y) to the shot zone's rectangle, in pitch units (0 inside it)."""
    start, half_width = ZONE_RECTANGLES[zone]
    return math.hypot(max(start - x, 0.0), max(abs(y) - half_width, 0.0))


def _shot_terms(zone: str, step_reward: float) -> tuple[RewardTerm, ...]:
    """v1's shot term of the zone as three: the shot (the episode's first also paid the rest of the episode's
    per-step reward), the goal bonus (the rest of the episode's per-step reward, and the margin when its last
    shot came from the zone) and the approach to the zone."""
    def shot(events: StepEvents) -> float:
        if events.shot_zone != zone:
            return 0.0
        return 1.0 + (step_reward * events.steps_left / _SHOT_SCALE if events.first_zone_shot else 0.0)

    def scored(events: StepEvents) -> float:
        if events.goals_for <= 0:
            return 0.0
        return step_reward * events.steps_left + (GOAL_MARGIN if events.goal_shot_zone == zone else 0.0)

    param = f"shot_{zone}"
    return (RewardTerm(param, shot, _SHOT_SCALE, param), RewardTerm(f"scored_{zone}", scored, 1.0, param),
            RewardTerm(f"approach_{zone}", potential_shaping(lambda x, y: -zone_distance(x, y, zone) / PITCH_LENGTH),
                       1.0, param))


def _possession(events: StepEvents) -> float:
    won = events.possession_won and not events.possession_won_after_shot
    lost = events.possession_lost and not events.possession_lost_to_shot
    return float(won) - float(lost)


def _move_term(kind: str) -> RewardTerm:
    return RewardTerm(f"move_{kind}", lambda e: float(kind in (e.carrier_move, e.flight_move, e.shot_move)),
                      PER_STEP_SCALE, f"move_{kind}")


def _v2(terms_v1: tuple[RewardTerm, ...]) -> tuple[RewardTerm, ...]:
    """v1's terms in v1's order, with the changes of the module docstring in place of the terms they replace."""
    out: list[RewardTerm] = []
    for term in terms_v1:
        if term.name == "get_possession":
            out.append(RewardTerm("get_possession", _possession, term.scale))
        elif term.name.startswith("shot_"):
            out += _shot_terms(term.name.removeprefix("shot_"), max_step_reward(3))
        elif term.name.startswith("move_"):
            out.append(_move_term(term.name.removeprefix("move_")))
        else:
            out.append(term)
    return tuple(out)


TERMS_SINGLE_PLAYER_V2: tuple[RewardTerm, ...] = _v2(TERMS_SINGLE_PLAYER_V1)
"""``grf_single_player_v2``'s terms: v1's, with the changes of the module docstring."""

TERMS_TWO_PLAYER_V2: tuple[RewardTerm, ...] = _v2(TERMS_TWO_PLAYER_V1)
"""``grf_two_player_v2``'s terms: v1's, with the changes of the module docstring."""
