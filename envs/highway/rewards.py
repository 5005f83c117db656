"""Style-weighted reward terms of the Highway scenario (paper Table 5).

One named term per meta-behaviour. A style vector (``envs.styles.HIGHWAY``)
weights or parameterises each term; the env sums the terms and puts them in
``info["reward_terms"]``. With ``v`` the ego's forward speed, ``ttc`` its time to
collision with the vehicle ahead capped at the horizon ``H``, and the style
parameters written as ω:

==============  ======  =====================================================
term            type    value per step
==============  ======  =====================================================
collision       Basic   ``collision`` (−1) if the ego crashed, else 0
speed           Float   ``c_speed · clip(1 − |v − v*| / (v_max − v_min), 0, 1)``
                        with the target ``v* = v_min + ω_speed · (v_max − v_min)``
ttc             Float   ``c_ttc · ω_ttc · ttc / H``
change_lane     Float   ``c_change · (2 ω_change_lane − 1)`` on a step whose
                        action moved the target lane, else 0
lane_left ...   Bool    ``c_lane · ω_lane_<g>`` while the ego is in lane group
                        ``g`` (left lane / two middle lanes / right lane)
==============  ======  =====================================================

Speed follows the paper's description (A.3): the parameter picks a speed
between the minimum and the maximum to hold, so ω = 0 still rewards driving
slowly. TTC is a plain weight (ω = 0: no concern for the gap ahead). Change
Lane is signed so that ω = 0 discourages, 0.5 ignores and 1 encourages lane
changes; only an action that actually moved the target lane counts, so that a
policy cannot collect it by steering into the road edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from envs.styles import HIGHWAY

LANE_GROUPS: tuple[str, ...] = ("left", "middle", "right")
"""Lane groups of Table 5's Lane (1, 2, 3): leftmost lane, the lanes between, rightmost lane."""

LANE_OPTIONS: dict[str, str] = {"left": "lane_left", "middle": "lane_middle", "right": "lane_right"}
"""Lane group -> the Bool style parameter that asks for it."""

TERM_NAMES: tuple[str, ...] = ("collision", "speed", "ttc", "change_lane", "lane_left", "lane_middle", "lane_right")
"""Names of the reward terms, in the order they appear in ``info["reward_terms"]``."""


@dataclass(frozen=True)
class RewardCoefficients:
    """Scale of each reward term; the style decides how it is used (see the module table)."""

    collision: float = -1.0
    """Basic penalty for a crash (Table 5: −1)."""
    speed: float = 0.4
    """Largest per-step reward for holding the style's target speed."""
    ttc: float = 0.2
    """Per-step reward for a time to collision at the horizon, at ω_ttc = 1."""
    change_lane: float = 0.2
    """Size of the reward (ω > 0.5) or penalty (ω < 0.5) for one lane change."""
    lane: float = 0.2
    """Per-step reward for being in a lane group the style asks for."""


def lane_group(lane_id: int, lanes_count: int) -> str:
    """The lane group of a lane: lane 0 is the leftmost in highway-env, ``lanes_count - 1`` the rightmost."""
    if lanes_count < 3:
        raise ValueError(f"lane groups need at least 3 lanes, the road has {lanes_count}")
    if not 0 <= lane_id < lanes_count:
        raise ValueError(f"lane {lane_id} is not on a road of {lanes_count} lanes")
    if lane_id == 0:
        return "left"
    if lane_id == lanes_count - 1:
        return "right"
    return "middle"


def target_speed_mps(speed_param: float, speed_range_mps: tuple[float, float]) -> float:
    """The speed the Speed term rewards: ω_speed mapped linearly onto the speed range."""
    low, high = speed_range_mps
    return low + float(speed_param) * (high - low)


def reward_terms(
    style: np.ndarray,
    *,
    speed_mps: float,
    ttc_s: float,
    lane_group_name: str,
    lane_changed: bool,
    crashed: bool,
    coefficients: RewardCoefficients,
    speed_range_mps: tuple[float, float],
    ttc_horizon_s: float,
) -> dict[str, float]:
    """Every term of the module table for one step; their sum is the step's reward.

    ``style`` is a validated ``HIGHWAY`` vector; ``ttc_s`` is already capped at
    ``ttc_horizon_s``.
    """
    if lane_group_name not in LANE_GROUPS:
        raise ValueError(f"unknown lane group {lane_group_name!r}; expected one of {LANE_GROUPS}")
    w = {name: float(style[HIGHWAY.index(name)]) for name in HIGHWAY.names}
    low, high = speed_range_mps
    speed_match = 1.0 - abs(speed_mps - target_speed_mps(w["speed"], speed_range_mps)) / (high - low)
    terms = {
        "collision": coefficients.collision * float(crashed),
        "speed": coefficients.speed * float(np.clip(speed_match, 0.0, 1.0)),
        "ttc": coefficients.ttc * w["ttc"] * min(ttc_s, ttc_horizon_s) / ttc_horizon_s,
        "change_lane": coefficients.change_lane * (2.0 * w["change_lane"] - 1.0) * float(lane_changed),
    }
    for group, option in LANE_OPTIONS.items():
        terms[option] = coefficients.lane * w[option] * float(lane_group_name == group)
    return terms


def total_reward(terms: Mapping[str, float]) -> float:
    """The scalar reward: the plain sum of the named terms."""
    return float(sum(terms.values()))
