"""A safety shield for the highway ego: it vetoes the actions that lead into a collision it can see coming.

Shielded reinforcement learning (Alshiekh et al., AAAI 2018, "Safe Reinforcement
Learning via Shielding") puts a filter between the policy and the environment
that replaces an unsafe action with a safe one; the policy still chooses every
action the filter lets through. ``lcmsp/HighwayStyle-v3`` (``style_env_v3``) puts
this one in front of highway-v0's meta-actions, with the margins of the
scripted driver (:mod:`envs.highway.driver`), from the simulation's state:

* **Lane changes** into a lane that is off the road, or whose gap ahead or behind
  is under its margin (plus 1.5 s of the closing speed of the car there), become
  IDLE.
* **Braking.** When the time to collision with the car ahead in the ego's lane is
  under ``brake_ttc_s`` or the gap under ``brake_gap_m``, any action but a lane
  change the first rule lets through (an escape) becomes SLOWER.
* **Speeding up** without room ahead for the faster speed (``brake_gap_m`` plus
  ``faster_headway_s`` of it plus ``faster_closing_s`` of the closing speed it
  would have) becomes IDLE.
* **Steering** (``steer``, off by default; ``lcmsp/HighwayStyle-v5`` turns it on).
  The ego's slowest target speed is 20 m/s, so braking cannot stop it closing on
  a car ahead that drives slower: without steering it follows that car pressing
  SLOWER until it hits it (every crash of the v4 policy at Speed 1 in 48 drives
  was of this kind). With ``steer``, once such a car is within ``steer_gap_m`` or
  ``steer_ttc_s``, any action becomes a change into the neighbouring lane that
  clears the lane-change margins (the one with more room ahead), while one does.
  Measured, it removes that crash and not the risk: the drives it changes meet
  such cars with both neighbouring lanes taken (docs/highway.md, "v5").

Without steering, a car slower than the ego's lowest target speed can still be
hit when no neighbouring lane is open, and a car behind can still run into the ego.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.highway.fast_sim import NeighbourIndex

# highway-env's DiscreteMetaAction indices.
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = 0, 1, 2, 3, 4


@dataclass
class LaneView:
    """The nearest vehicles ahead of and behind the ego in one lane (gaps bumper to bumper, m; speeds m/s)."""

    exists: bool
    front_gap: float = np.inf
    front_speed: float = np.inf
    rear_gap: float = np.inf
    rear_speed: float = -np.inf

    def closing_front(self, speed: float) -> float:
        """How fast the ego closes on the car ahead in this lane (0 with none, or when it pulls away)."""
        return max(speed - self.front_speed, 0.0) if np.isfinite(self.front_speed) else 0.0

    def ttc_front(self, speed: float) -> float:
        """Seconds until the ego at ``speed`` reaches the car ahead in this lane (inf when it does not close)."""
        closing = speed - self.front_speed
        return self.front_gap / closing if closing > 0 else np.inf

    def closing_rear(self, speed: float) -> float:
        """How fast the car behind in this lane closes on the ego (0 with none, or when it falls back)."""
        return max(self.rear_speed - speed, 0.0) if np.isfinite(self.rear_speed) else 0.0

    def clears(self, speed: float, front_margin_m: float, rear_margin_m: float) -> bool:
        """Whether the ego at ``speed`` may move into this lane: its gaps clear the margins plus 1.5 s of closing."""
        return (self.exists and self.front_gap > front_margin_m + 1.5 * self.closing_front(speed)
                and self.rear_gap > rear_margin_m + 1.5 * self.closing_rear(speed))


def neighbour_lanes(road: Any, ego: Any, lanes_count: int) -> list[LaneView]:
    """The lane to the ego's left, its own and the one to its right (highway-env's "ahead" and "behind" rule)."""
    index = NeighbourIndex(road)
    _from, _to, lane_id = ego.lane_index
    x, half = float(ego.position[0]), ego.LENGTH / 2
    out = []
    for offset in (-1, 0, 1):
        target = lane_id + offset
        if not 0 <= target < lanes_count:
            out.append(LaneView(False))
            continue
        front, rear = index.neighbours(road, ego, (_from, _to, target))
        lane = LaneView(True)
        if front is not None:
            lane.front_gap = float(front.position[0]) - x - half - front.LENGTH / 2
            lane.front_speed = float(front.velocity[0])
        if rear is not None:
            lane.rear_gap = x - float(rear.position[0]) - half - rear.LENGTH / 2
            lane.rear_speed = float(rear.velocity[0])
        out.append(lane)
    return out


@dataclass(frozen=True)
class ShieldSettings:
    """The shield's margins (the scripted driver's defaults, tuned on highway-v0's 50 vehicles)."""

    brake_ttc_s: float = 1.0
    """Brake when the time to collision with the car ahead is under this..."""
    brake_gap_m: float = 8.0
    """...or the gap ahead is under this."""
    front_margin_m: float = 10.0
    """A lane to move into needs this gap ahead, plus 1.5 s of the closing speed on the car there..."""
    rear_margin_m: float = 5.0
    """...and this gap behind, plus 1.5 s of the closing speed of the car behind there."""
    faster_headway_s: float = 0.5
    """Speed up only with a gap ahead of ``brake_gap_m`` plus this many seconds at the faster speed..."""
    faster_closing_s: float = 1.0
    """...plus this many seconds of the closing speed the faster speed would have on the car ahead."""
    steer: bool = False
    """Change lanes away from a car ahead that braking cannot keep clear of (module docstring)."""
    steer_gap_m: float = 15.0
    """Steer once such a car is nearer than this (bumper to bumper)..."""
    steer_ttc_s: float = 4.0
    """...or the time to collision with it is under this."""


def brake_needed(own: LaneView, speed: float, settings: ShieldSettings) -> bool:
    """Whether the car ahead in the ego's lane is within the braking margins."""
    return own.ttc_front(speed) < settings.brake_ttc_s or own.front_gap < settings.brake_gap_m


def room_to_speed_up(own: LaneView, faster_mps: float, settings: ShieldSettings) -> bool:
    """Whether the gap ahead leaves room for the next target speed up, ``faster_mps``."""
    s = settings
    closing = max(faster_mps - own.front_speed, 0.0) if np.isfinite(own.front_speed) else 0.0
    return own.front_gap > s.brake_gap_m + s.faster_headway_s * faster_mps + s.faster_closing_s * closing


def braking_cannot_keep_clear(own: LaneView, speed: float, slowest_mps: float, settings: ShieldSettings) -> bool:
    """Whether the car ahead drives slower than the ego can (``slowest_mps``) and is within the steering margins."""
    return own.front_speed < slowest_mps and (
        own.front_gap < settings.steer_gap_m or own.ttc_front(speed) < settings.steer_ttc_s)


def escape_lane(lanes: list[LaneView], speed: float, settings: ShieldSettings, asked: int) -> int | None:
    """LANE_LEFT or LANE_RIGHT into the neighbouring lane that clears the lane-change margins (more room ahead
    first, then the side ``asked`` names, then the left), or None when neither does."""
    open_sides = [(lane.front_gap, action == asked, action == LANE_LEFT, action)
                  for action, lane in ((LANE_LEFT, lanes[0]), (LANE_RIGHT, lanes[2]))
                  if lane.clears(speed, settings.front_margin_m, settings.rear_margin_m)]
    return max(open_sides)[3] if open_sides else None


class SafetyShield:
    """Replaces an unsafe meta-action of a highway-env ego by a safe one (module docstring)."""

    def __init__(self, settings: ShieldSettings | None = None) -> None:
        self.settings = settings or ShieldSettings()

    def filter(self, road: Any, ego: Any, lanes_count: int, action: int) -> int:
        """The action to take instead of ``action`` (``action`` itself when it is safe)."""
        s = self.settings
        lanes = neighbour_lanes(road, ego, lanes_count)
        speed = float(ego.velocity[0])
        if action in (LANE_LEFT, LANE_RIGHT):
            target = lanes[0] if action == LANE_LEFT else lanes[2]
            if target.clears(speed, s.front_margin_m, s.rear_margin_m):
                return action  # a safe change, an escape from a closing car included
            action = IDLE
        if s.steer and ego.target_lane_index == ego.lane_index and braking_cannot_keep_clear(
                lanes[1], speed, float(min(ego.target_speeds)), s):
            escape = escape_lane(lanes, speed, s, action)
            if escape is not None:
                return escape
        if brake_needed(lanes[1], speed, s):
            return SLOWER
        if action == FASTER:
            index = int(ego.speed_index)
            speeds = ego.target_speeds
            if index + 1 < len(speeds) and not room_to_speed_up(lanes[1], float(speeds[index + 1]), s):
                return IDLE
        return action
