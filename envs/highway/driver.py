"""A scripted driver that follows the highway style parameters: a teacher for imitation (``marl.imitation``).

The policies trained by PPO alone learn the lane styles but drive at 20 m/s
whatever Speed asks, because at highway-v0's density a fast car has to
overtake and they never learn to (docs/highway.md, docs/training.md). This
driver does it by rule, from the simulation's state, so a policy can first
imitate it and then be trained on the style rewards (docs/training.md,
"Highway: imitation, then PPO"):

* **Speed** picks the target speed (20 / 25 / 30 m/s at ω 0 / 0.5 / 1, the
  nearest of highway-env's three) and presses FASTER or SLOWER toward it when
  the lane ahead allows.
* **Lane preference** picks the lanes to drive in; the car moves toward them
  whenever the lane next to it is safe.
* **Overtaking.** When the car ahead is slower than the target speed and near
  (time to collision under ``overtake_ttc_s`` or a short gap), the car moves to
  a neighbouring lane with a longer gap ahead, if that lane's gap ahead and
  behind clear the margins (the margin behind grows with how fast the car there
  closes). A one-lane group (left or right) may be left to overtake and is
  returned to as soon as it is safe; else the car brakes and follows.
* **Change Lane** sets how often the car may change lanes, the Table 10 rates:
  at most one change at a low ω (to reach an asked lane), two or three in an
  episode at a middle ω (no sooner than ``mid_interval_s`` after the previous
  one, and the car changes by itself to reach two), and at a high ω a change
  whenever ``high_interval_s`` passed and a neighbouring lane is safe.
* **TTC** sets the headway: at a high ω the car does not close on the car
  ahead (it slows to its speed while the gap is under ``far_gap_m``); at a low ω it
  drives on up to the braking margins.

A crash is avoided first: the car brakes when the time to collision or the gap
ahead falls under the braking margins, whatever the style.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.highway.shield import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, SLOWER, LaneView, ShieldSettings, neighbour_lanes
from envs.styles import HIGHWAY


@dataclass(frozen=True)
class DriverSettings:
    """The driver's margins (metres, seconds); the defaults were tuned on highway-v0's 50 vehicles. Those it
    shares with the v3 safety shield take the shield's defaults, so the two keep the same margins."""

    brake_ttc_s: float = ShieldSettings.brake_ttc_s
    """Brake when the time to collision with the car ahead is under this."""
    brake_headway_s: float = 0.0
    """Brake when the gap ahead is under this many seconds at the car's speed (plus ``brake_gap_m``)."""
    brake_gap_m: float = ShieldSettings.brake_gap_m
    escape_gap_m: float = 60.0
    """Closing on a car slower than the lowest target speed within this gap, the car changes lanes if it safely can..."""
    crawl_gap_m: float = 25.0
    """...and it moves into no lane with such a car nearer ahead than this."""
    faster_headway_s: float = ShieldSettings.faster_headway_s
    """Speed up only with a gap ahead of ``brake_gap_m`` plus this many seconds at the faster speed..."""
    faster_closing_s: float = ShieldSettings.faster_closing_s
    """...plus this many seconds of the closing speed the faster speed would have on the car ahead."""
    overtake_ttc_s: float = 2.0
    """Look for a faster lane when the time to collision ahead is under this..."""
    overtake_gap_m: float = 40.0
    """...or the gap ahead is under this and the car ahead is slower than the target speed."""
    front_margin_m: float = ShieldSettings.front_margin_m
    """A lane to move into needs this gap ahead, plus 1.5 s of the closing speed on the car there."""
    rear_margin_m: float = ShieldSettings.rear_margin_m
    """...and this gap behind, plus 1.5 s of the closing speed of the car behind there."""
    far_gap_m: float = 60.0
    """At a high TTC the car does not close on a car ahead nearer than this."""
    mid_interval_s: float = 12.0
    """At a middle Change Lane, the least time between two changes."""
    fast_interval_s: float = 4.0
    """At a middle Change Lane and a high Speed, the least time between two overtakes."""
    high_interval_s: float = 4.0
    """At a high Change Lane, a change as soon as this passed since the previous one."""
    outside_share: float = 0.3
    """A one-lane group is left to overtake only while the car spent less than this share of the time outside it."""
    settle_s: float = 1.0
    """The least time between two changes of any kind (a change takes about this long)."""
    close_follow_m: float = 100.0
    """At a low TTC the car does not overtake, and drives at the top speed while a car is ahead nearer than this."""


def _level(value: float) -> str:
    """A Float parameter's Table 10 level."""
    return "low" if value < 0.25 else "high" if value > 0.75 else "mid"


class StyleDriver:
    """Acts for a ``HighwayStyleEnv`` (any version) from its simulation; call :meth:`reset` at each episode start."""

    def __init__(self, settings: DriverSettings | None = None) -> None:
        self.settings = settings or DriverSettings()
        self.reset()

    def reset(self) -> None:
        self._elapsed_s = 0.0
        self._outside_s = 0.0  # time spent outside the asked lanes so far
        self._lane: int | None = None
        self._since_change_s = 0.0  # since the previous change or the episode's start, as the env's T(ω) counts
        self._changes = 0
        self._min_speed = 20.0  # the lowest target speed, read from the ego at each step

    # ------------------------------------------------------------------ acting
    def act(self, env: Any) -> int:
        """The action for ``env``'s current state (``env``: the gymnasium env, or a wrapper with ``inner``)."""
        env = getattr(env, "inner", env)
        sim = env.sim
        ego, road = sim.vehicle, sim.road
        step_s = 1.0 / env.config.policy_frequency_hz
        lanes_count = env.config.lanes_count
        lane = int(ego.lane_index[2])
        if self._lane is None:
            self._lane = lane
        elif lane != self._lane:
            self._lane, self._since_change_s, self._changes = lane, 0.0, self._changes + 1
        else:
            self._since_change_s += step_s
        style = dict(zip(HIGHWAY.names, env.style.tolist()))
        speed = float(ego.velocity[0])
        self._min_speed = float(ego.target_speeds[0])
        target_index = int(round(2 * float(np.clip(style["speed"], 0.0, 1.0))))
        target_speed = float(ego.target_speeds[target_index])
        lanes = neighbour_lanes(road, ego, lanes_count)
        own = lanes[1]
        preferred = self._preferred(style, lanes_count)
        if lane not in preferred:
            self._outside_s += step_s
        self._elapsed_s += step_s

        changing = int(ego.target_lane_index[2]) != lane
        if not changing:
            move = self._lane_move(style, lane, lanes, preferred, speed, target_speed)
            if move is not None:
                return move
        return self._speed_action(style, ego, own, speed, target_index, target_speed)

    # ----------------------------------------------------------------- private
    @staticmethod
    def _preferred(style: dict[str, float], lanes_count: int) -> set[int]:
        groups = {"lane_left": {0}, "lane_middle": set(range(1, lanes_count - 1)), "lane_right": {lanes_count - 1}}
        asked = [groups[name] for name in groups if style[name] >= 0.5]
        return set().union(*asked) if asked else set(range(lanes_count))

    def _safe(self, lane: LaneView, speed: float, escaping: bool = False) -> bool:
        """Whether moving into ``lane`` leaves room ahead and behind (and, unless ``escaping``, no car slower
        than the lowest target speed near ahead)."""
        s = self.settings
        crawling = not escaping and lane.front_gap < s.crawl_gap_m and lane.front_speed < self._min_speed + 0.5
        return lane.clears(speed, s.front_margin_m, s.rear_margin_m) and not crawling

    def _may_change(self, style: dict[str, float], reason: str) -> bool:
        """Whether Change Lane allows a change now, for ``reason``: ``group`` (reaching an asked lane: always),
        ``escape`` (from a car slower than the lowest target speed: the one change a low ω allows),
        ``overtake`` (more often when Speed is high; never at a low ω) or ``own`` (for its own sake)."""
        s = self.settings
        if self._since_change_s < s.settle_s:
            return False
        level = _level(style["change_lane"])
        if reason == "group" or level == "high":
            return True
        if level == "low":
            return reason == "escape" and self._changes == 0
        if reason == "escape":
            return True
        if reason == "overtake" and _level(style["speed"]) == "high":
            return self._since_change_s >= s.fast_interval_s
        return self._changes < 3 and self._since_change_s >= s.mid_interval_s

    def _lane_move(self, style: dict[str, float], lane: int, lanes: list[LaneView], preferred: set[int],
                   speed: float, target_speed: float) -> int | None:
        s = self.settings
        own = lanes[1]
        commands = {-1: LANE_LEFT, 1: LANE_RIGHT}
        # Escape a car slower than the lowest target speed: braking cannot keep the gap.
        closing = speed - own.front_speed
        if (closing > 0 and own.front_gap < s.escape_gap_m and own.front_speed < self._min_speed + 0.5
                and self._may_change(style, "escape")):
            options = [(lanes[1 + step].front_gap + (50.0 if lane + step in preferred else 0.0), step)
                       for step in (-1, 1) if self._safe(lanes[1 + step], speed, escaping=True)
                       and lanes[1 + step].front_gap > own.front_gap + 10.0]
            if options:
                return commands[max(options)[1]]
        # Back toward the asked lanes.
        if lane not in preferred:
            step = -1 if min(preferred) < lane else 1
            if self._safe(lanes[1 + step], speed) and self._may_change(style, "group"):
                return commands[step]
        # Overtake a slower car ahead.
        closing = speed - own.front_speed
        ttc = own.front_gap / closing if closing > 0 else np.inf
        blocked = own.front_speed < target_speed - 1.0 and (ttc < s.overtake_ttc_s or own.front_gap < s.overtake_gap_m)
        if _level(style["ttc"]) == "low":
            blocked = False  # keep a car ahead: a low TTC follows it
        if blocked and self._may_change(style, "overtake"):
            single_group = len(preferred) == 1
            options = []
            for step in (-1, 1):
                candidate = lanes[1 + step]
                inside = (lane + step) in preferred
                # A one-lane group is left to overtake only while the car has spent under a third of the
                # episode so far outside it (the criterion asks for more than half of it inside).
                leave = single_group and self._outside_s < s.outside_share * self._elapsed_s
                if not (inside or leave or lane not in preferred):
                    continue
                if self._safe(candidate, speed) and candidate.front_gap > own.front_gap + 10.0:
                    options.append((candidate.front_gap + (50.0 if inside else 0.0), step))
            if options:
                return commands[max(options)[1]]
        # Change lanes by itself, as often as Change Lane asks.
        level = _level(style["change_lane"])
        wants = (level == "high" and self._since_change_s >= s.high_interval_s) or (
            level == "mid" and self._changes < 2 and self._since_change_s >= s.mid_interval_s)
        if wants and lane in preferred:
            options = [(lanes[1 + step].front_gap, step) for step in (-1, 1)
                       if (lane + step) in preferred and self._safe(lanes[1 + step], speed)]
            if options:
                return commands[max(options)[1]]
        return None

    def _speed_action(self, style: dict[str, float], ego: Any, own: LaneView, speed: float, target_index: int,
                      target_speed: float) -> int:
        s = self.settings
        closing = speed - own.front_speed
        ttc = own.front_gap / closing if closing > 0 else np.inf
        index = int(ego.speed_index)
        if ttc < s.brake_ttc_s or own.front_gap < s.brake_gap_m + s.brake_headway_s * speed:
            return SLOWER
        if _level(style["ttc"]) == "high" and closing > 0 and own.front_gap < s.far_gap_m:
            return SLOWER if index > 0 else IDLE
        if _level(style["ttc"]) == "low" and own.front_gap < s.close_follow_m:
            target_index = len(ego.target_speeds) - 1  # close in on the car ahead
        if index < target_index:
            # Speed up only with room ahead for the faster speed.
            faster = float(ego.target_speeds[index + 1])
            room = s.brake_gap_m + s.faster_headway_s * faster + s.faster_closing_s * max(faster - own.front_speed, 0.0)
            return FASTER if own.front_gap > room else IDLE
        if index > target_index:
            return SLOWER
        return IDLE
