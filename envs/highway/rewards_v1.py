"""Reward terms of ``lcmsp/HighwayStyle-v1``: every style pays only for what its criterion measures.

v0 (:mod:`envs.highway.rewards`) taught its policy never to change lanes and
to crash at high speed (docs/results.md): its Change Lane term paid for moves
of the target lane, nothing at ω = 0.5 and nothing on average, lane
preference paid only once the car was in the lane, and a crash cost one step
of driving. v1 changes four things, with ω the style parameters, ``p`` the
ego's continuous lane position (lane id plus its lateral offset in lane
widths), ``n`` the lane count and ``R`` the largest per-step reward of the
driving terms (``c_speed + c_ttc + c_lane``):

================  =====================================================================
term              value per step
================  =====================================================================
collision         ``−R · min(steps left, H)`` on a crash: what the best driving would
                  earn over the rest of the episode, up to the discount's horizon ``H``
speed, ttc        as in v0
change_lane       on a step where the ego crossed into another lane (a *completed*
                  change): ``+c_change`` if at least ``T(ω) = T_1 / ω²`` seconds passed
                  since its previous completed change (or the episode start), else
                  ``−c_change``; ``T(ω)`` beyond the episode's duration never pays
lane_<g>          as in v0: ``c_lane · ω_g`` while in lane group ``g``
lane_shaping      ``γ Φ(s') − Φ(s)`` with ``Φ(s) = −c_shape · Σ_g ω_g d_g(p) / (n − 1)``,
                  ``d_g`` the distance in lanes to the nearest lane of group ``g``;
                  ``Φ = 0`` after a crash (the episode's terminal state)
================  =====================================================================

* **Change Lane** counts what its criterion counts (completed changes per
  minute, :mod:`envs.highway.metrics`): a command into the road edge, or one
  cancelled by the next, crosses no lane line and earns nothing. The interval
  ``T(ω)`` makes every level a rate to aim at: ω = 1 pays a change every 2.5 s,
  ω = 0.5 every 10 s, ω < 0.25 never (40 s episodes), so low styles are told
  not to change and middle ones to change now and then.
* **Lane shaping** is potential-based (Ng, Harada and Russell, 1999:
  ``F = γΦ(s') − Φ(s)``), so it does not change which policy is optimal; it
  pays on the way to the asked lanes, where v0 paid nothing until arrival.
* **Collision** outweighs every reward a crash could buy: the driving terms
  pay at most ``R`` a step, so the discounted future is worth less than
  ``R · min(steps left, H)`` with ``H = 1 / (1 − γ)``.

The observation adds two features for the terms that depend on time: the
share of the episode left (the collision cost) and the time since the last
completed lane change (the interval), both in [0, 1].
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from envs.highway.rewards import LANE_GROUPS, LANE_OPTIONS, RewardCoefficients, reward_terms
from envs.styles import HIGHWAY

TERMS: tuple[str, ...] = ("collision", "speed", "ttc", "change_lane", "lane_left", "lane_middle", "lane_right",
                          "lane_shaping")
"""The v1 reward terms, in the order of ``info["reward_terms"]``."""


@dataclass(frozen=True)
class RewardCoefficientsV1:
    """Scales of the v1 terms (see the module table)."""

    speed: float = 0.4
    """Largest per-step reward for holding the style's target speed."""
    ttc: float = 0.2
    """Per-step reward for a time to collision at the horizon, at ω_ttc = 1."""
    lane: float = 0.2
    """Per-step reward for being in a lane group the style asks for."""
    change_lane: float = 0.5
    """Reward (interval kept) or penalty (too soon, or a low style) for one completed lane change."""
    change_interval_s: float = 2.5
    """``T_1``: the interval between paid lane changes at ω_change_lane = 1; ``T(ω) = T_1 / ω²``."""
    lane_shaping: float = 1.0
    """``c_shape``: the potential's depth, from the far side of the road to the asked lane group."""
    shaping_gamma: float = 0.99
    """γ of the shaping term; set it to the training discount for the exact Ng et al. invariance."""
    collision_horizon_steps: int = 100
    """``H``: steps of best driving a crash costs at most (1 / (1 − γ) at γ = 0.99)."""

    @property
    def max_step_reward(self) -> float:
        """``R``: the most the per-step driving terms can pay together."""
        return self.speed + self.ttc + self.lane

    @functools.cached_property
    def driving(self) -> RewardCoefficients:
        """v0's coefficients of the terms v1 keeps (speed, TTC, lane groups), built once."""
        return RewardCoefficients(speed=self.speed, ttc=self.ttc, lane=self.lane)


def change_interval_s(omega: float, interval_at_one_s: float) -> float:
    """``T(ω) = T_1 / ω²``: seconds between paid lane changes (infinite at ω = 0)."""
    omega = float(omega)
    return np.inf if omega <= 0.0 else interval_at_one_s / omega**2


def lane_distances(position: float, lanes_count: int) -> dict[str, float]:
    """Distance, in lanes, from continuous lane position ``position`` to the nearest lane of each group."""
    last = lanes_count - 1
    return {
        "left": abs(position),
        "middle": max(0.0, 1.0 - position, position - (last - 1)),
        "right": abs(last - position),
    }


def lane_potential(style: np.ndarray, position: float, lanes_count: int, scale: float) -> float:
    """``Φ(s) = −c_shape · Σ_g ω_g d_g(p) / (n − 1)``: zero in the asked lanes, lower the farther away."""
    distances = lane_distances(position, lanes_count)
    total = sum(float(style[HIGHWAY.index(LANE_OPTIONS[g])]) * distances[g] for g in LANE_GROUPS)
    return -scale * total / (lanes_count - 1)


def reward_terms_v1(
    style: np.ndarray,
    *,
    speed_mps: float,
    ttc_s: float,
    lane_group_name: str,
    lane_change_completed: bool,
    since_change_s: float,
    crashed: bool,
    steps_left: int,
    potential_before: float,
    potential_after: float,
    coefficients: RewardCoefficientsV1,
    speed_range_mps: tuple[float, float],
    ttc_horizon_s: float,
    episode_s: float,
) -> dict[str, float]:
    """Every v1 term for one step (module table); their sum is the step's reward.

    ``since_change_s`` is the time from the previous completed change (or the
    episode start) to this step; ``potential_after`` is Φ of the new state,
    which the caller sets to 0 after a crash.
    """
    shared = reward_terms(
        style, speed_mps=speed_mps, ttc_s=ttc_s, lane_group_name=lane_group_name, lane_changed=False,
        crashed=False, speed_range_mps=speed_range_mps, ttc_horizon_s=ttc_horizon_s,
        coefficients=coefficients.driving,
    )
    c = coefficients
    change = 0.0
    if lane_change_completed:
        interval = change_interval_s(style[HIGHWAY.index("change_lane")], c.change_interval_s)
        paid = interval <= episode_s and since_change_s >= interval
        change = c.change_lane if paid else -c.change_lane
    terms = {
        "collision": -c.max_step_reward * min(steps_left, c.collision_horizon_steps) * float(crashed),
        "speed": shared["speed"],
        "ttc": shared["ttc"],
        "change_lane": change,
    }
    for option in LANE_OPTIONS.values():
        terms[option] = shared[option]
    terms["lane_shaping"] = c.shaping_gamma * potential_after - potential_before
    return terms


def total_reward(terms: Mapping[str, float]) -> float:
    """The scalar reward: the plain sum of the named terms."""
    return float(sum(terms.values()))
