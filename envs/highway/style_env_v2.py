"""``lcmsp/HighwayStyle-v2``: v1, observing the gaps around the ego in its own and the neighbouring lanes.

The v1 policies follow the lane styles but not Speed: at 28-30 m/s through
highway-v0's traffic a car has to overtake, and a scripted overtaker that
meets the Speed targets does it by checking the gap ahead and behind in the
lane it moves into (docs/highway.md). v1 observes the 7 nearest vehicles in
distance order, from which a policy has to work those gaps out. v2 gives them
directly: for the lane to the left, the ego's lane and the lane to the right,

============  ==========================================================================
feature       value
============  ==========================================================================
exists        1 if the lane is on the road, else 0 (and the rest of its features 0)
front_gap     bumper-to-bumper distance to the nearest vehicle ahead in that lane,
              divided by ``GAP_RANGE_M`` and clipped to [0, 1]; 1 with none ahead
front_closing (ego's speed - its speed) / ``CLOSING_RANGE_MPS``, clipped to [-1, 1];
              0 with none ahead
rear_gap      the same for the nearest vehicle behind
rear_closing  (its speed - ego's speed) / ``CLOSING_RANGE_MPS``, clipped; 0 with none
============  ==========================================================================

"Ahead" and "behind" are highway-env's own rule (:meth:`Road.neighbour_vehicles`:
the nearest vehicle on that lane whose longitudinal coordinate is at least,
or below, the ego's), so a vehicle alongside counts as ahead with a gap of 0:
that lane is blocked. Speeds are along the road (x). The 15 values come after
v1's two time features and before the style vector. Simulation, actions,
rewards, metrics and criteria are v1's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from envs.highway.shield import neighbour_lanes
from envs.highway.style_env_v1 import HighwayStyleEnvV1
from envs.styles import HIGHWAY

LANE_GAP_FEATURES: tuple[str, ...] = ("exists", "front_gap", "front_closing", "rear_gap", "rear_closing")
"""The features of each observed lane, in order."""
LANE_OFFSETS: tuple[int, ...] = (-1, 0, 1)
"""The observed lanes, relative to the ego's (lane ids grow to the right)."""
GAP_RANGE_M = 100.0
"""Gaps are divided by this and clipped to 1 (and a lane with no vehicle there reads 1)."""
CLOSING_RANGE_MPS = 10.0
"""Closing speeds are divided by this and clipped to [-1, 1]."""


def lane_gaps(road: Any, ego: Any, lanes_count: int) -> np.ndarray:
    """The (3 * 5,) lane-gap features of ``ego`` on ``road`` (module table), left lane first.

    The road must be highway-v0's: straight lanes along the x axis (what
    :func:`~envs.highway.shield.neighbour_lanes` indexes).
    """
    ego_vx = float(ego.velocity[0])
    out = np.zeros((len(LANE_OFFSETS), len(LANE_GAP_FEATURES)), dtype=np.float32)
    for row, lane in enumerate(neighbour_lanes(road, ego, lanes_count)):
        if not lane.exists:
            continue  # off the road: exists 0, both gaps 0 (blocked), no closing speed
        out[row, 0] = 1.0
        out[row, 1] = min(max(lane.front_gap / GAP_RANGE_M, 0.0), 1.0)  # 1 with none ahead (an infinite gap)
        out[row, 3] = min(max(lane.rear_gap / GAP_RANGE_M, 0.0), 1.0)
        if np.isfinite(lane.front_speed):
            out[row, 2] = min(max((ego_vx - lane.front_speed) / CLOSING_RANGE_MPS, -1.0), 1.0)
        if np.isfinite(lane.rear_speed):
            out[row, 4] = min(max((lane.rear_speed - ego_vx) / CLOSING_RANGE_MPS, -1.0), 1.0)
    return out.reshape(-1)


class HighwayStyleEnvV2(HighwayStyleEnvV1):
    """v1 with the lane-gap features before the style vector (module docstring)."""

    def _observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = super()._observation_bounds()
        split = low.size - HIGHWAY.dim  # the style vector stays last
        n = len(LANE_OFFSETS) * len(LANE_GAP_FEATURES)
        closing = np.array([name.endswith("closing") for name in LANE_GAP_FEATURES] * len(LANE_OFFSETS))
        extra_low = np.where(closing, -1.0, 0.0).astype(np.float32)
        extra_high = np.ones(n, np.float32)
        return (np.concatenate([low[:split], extra_low, low[split:]]),
                np.concatenate([high[:split], extra_high, high[split:]]))

    def _observation(self, kinematics: np.ndarray) -> np.ndarray:
        v1 = super()._observation(kinematics)
        split = v1.size - HIGHWAY.dim
        gaps = lane_gaps(self._sim.road, self._sim.vehicle, self.config.lanes_count)
        return np.concatenate([v1[:split], gaps, v1[split:]])
