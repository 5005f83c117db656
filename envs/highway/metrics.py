"""Driving metrics of the Highway scenario and the success criteria built on them.

Per step (``info`` of every step): forward speed, time to collision with the
vehicle ahead, lane and lane group, whether the action was a lane-change
command, whether it moved the target lane, whether the ego crossed into
another lane (a completed lane change), and whether the ego crashed.

Per episode (paper Table 3's indicators and Table 10's inputs): average speed,
average TTC, lane-change action ratio, completed lane changes per minute,
share of steps in each lane group, and whether the episode ended in a crash.

The Change Lane criterion counts completed lane changes per minute, not
lane-change commands: a command into the road edge, or one cancelled by the
next, moves nothing, and a policy can send them at every step without ever
leaving its lane (docs/highway.md).

Table 10 gives the success criteria in words only ("falls within a target
range", "exceeds a certain threshold"); the numbers are ours and all live in
:data:`SUCCESS_THRESHOLDS` (their reasoning is in ``docs/highway.md``). Every
criterion includes the paper's precondition that the ego did not crash.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import numpy as np

from envs.highway.rewards import LANE_GROUPS, LANE_OPTIONS, lane_group
from envs.styles import HIGHWAY, StyleKind

# highway-env's DiscreteMetaAction indices of the two lane-change commands.
LANE_CHANGE_ACTIONS = frozenset({0, 2})  # LANE_LEFT, LANE_RIGHT
# Same lateral margin as highway-env's neighbour search, so "the vehicle ahead"
# is the one the traffic's IDM model would follow.
_AHEAD_LANE_MARGIN_M = 1.0


@dataclass(frozen=True)
class StepMetrics:
    """What one step of driving looked like."""

    speed_mps: float
    """Forward speed, speed · cos(heading), as in highway-env's own speed reward."""
    ttc_s: float
    """Time to collision with the vehicle ahead in the ego's lane, capped at the horizon."""
    lane: int
    """Current lane id (0 = leftmost)."""
    lane_group: str
    """``left``, ``middle`` or ``right``."""
    lane_change_action: bool
    """The action was LANE_LEFT or LANE_RIGHT (counted by the Table 10 ratio)."""
    lane_changed: bool
    """The action moved the target lane (a lane change that can happen)."""
    crashed: bool
    lane_change_completed: bool = False
    """The ego is in another lane than one step before: it crossed a lane line."""

    def as_info(self) -> dict[str, Any]:
        return asdict(self)


def forward_speed_mps(vehicle: Any) -> float:
    return float(vehicle.speed * np.cos(vehicle.heading))


def time_to_collision_s(road: Any, vehicle: Any, horizon_s: float) -> float:
    """Time until ``vehicle`` reaches the vehicle ahead in its lane at current speeds, capped at ``horizon_s``.

    The gap is bumper to bumper; with no vehicle ahead, or one pulling away,
    the TTC is the horizon. Vehicles count as in the lane with highway-env's
    neighbour rule (within half a lane width plus 1 m of its centre line).
    """
    lane = road.network.get_lane(vehicle.lane_index)
    others = [v for v in road.vehicles if v is not vehicle]
    if not others:
        return horizon_s
    positions = np.array([v.position for v in others], dtype=np.float64)
    s_others, lateral = _lane_coordinates(lane, positions)
    s_ego = float(_lane_coordinates(lane, np.asarray(vehicle.position, dtype=np.float64)[None, :])[0][0])
    ahead = np.flatnonzero((np.abs(lateral) <= lane.width / 2 + _AHEAD_LANE_MARGIN_M) & (s_others >= s_ego))
    if ahead.size == 0:
        return horizon_s
    front = others[int(ahead[np.argmin(s_others[ahead])])]
    gap = float(np.min(s_others[ahead])) - s_ego - (vehicle.LENGTH + front.LENGTH) / 2
    closing = float(np.dot(vehicle.velocity - front.velocity, lane.direction))
    if gap <= 0.0:
        return 0.0
    if closing <= 0.0:
        return horizon_s
    return min(gap / closing, horizon_s)


def _lane_coordinates(lane: Any, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal and lateral coordinates of points on a straight lane."""
    delta = positions - lane.start
    return delta @ lane.direction, delta @ lane.direction_lateral


def measure_step(sim: Any, action: int | None, target_lane_before: int, ttc_horizon_s: float,
                 lane_before: int | None = None) -> StepMetrics:
    """The step metrics of highway-env ``sim``'s ego after it stepped with ``action``.

    ``lane_before`` is the ego's lane one step earlier (None at reset).
    """
    ego = sim.vehicle
    lanes_count = len(sim.road.network.all_side_lanes(ego.lane_index))
    lane_id = int(ego.lane_index[2])
    return StepMetrics(
        speed_mps=forward_speed_mps(ego),
        ttc_s=time_to_collision_s(sim.road, ego, ttc_horizon_s),
        lane=lane_id,
        lane_group=lane_group(lane_id, lanes_count),
        lane_change_action=action is not None and int(action) in LANE_CHANGE_ACTIONS,
        lane_changed=int(ego.target_lane_index[2]) != int(target_lane_before),
        crashed=bool(ego.crashed),
        lane_change_completed=lane_before is not None and lane_id != int(lane_before),
    )


@dataclass(frozen=True)
class EpisodeMetrics:
    """One episode's indicators (Table 3) and the inputs of the success criteria (Table 10)."""

    steps: int
    average_speed_mps: float
    average_ttc_s: float
    lane_change_action_ratio: float
    """Share of steps whose action was a lane-change command (Table 3 "change action ratio")."""
    lane_change_ratio: float
    """Share of steps whose action moved the target lane."""
    share_left: float
    share_middle: float
    share_right: float
    crashed: bool
    lane_changes_per_min: float = math.nan
    """Completed lane changes (lane lines crossed) per minute of driving: the Change Lane criterion
    (NaN in records written before it was measured)."""
    shield_share: float = 0.0
    """Share of steps whose action the safety shield replaced (``lcmsp/HighwayStyle-v3``; 0 without a shield)."""

    def share(self, group: str) -> float:
        if group not in LANE_GROUPS:
            raise ValueError(f"unknown lane group {group!r}; expected one of {LANE_GROUPS}")
        return float(getattr(self, f"share_{group}"))

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class EpisodeRecorder:
    """Accumulates :class:`StepMetrics` of the steps taken since the last reset."""

    def __init__(self, step_s: float = 0.1) -> None:
        """``step_s``: seconds per step (10 Hz by default), for the per-minute rate."""
        self._steps: list[StepMetrics] = []
        self._step_s = float(step_s)

    def reset(self) -> None:
        self._steps = []

    def record(self, step: StepMetrics) -> None:
        self._steps.append(step)

    def __len__(self) -> int:
        return len(self._steps)

    def summary(self, since: int = 0) -> EpisodeMetrics:
        """The episode so far (from step ``since`` on); before the first step every average is NaN."""
        steps = self._steps[since:]
        count = len(steps)

        def mean(values: list[float]) -> float:
            return float(np.mean(values)) if count else math.nan

        return EpisodeMetrics(
            steps=count,
            average_speed_mps=mean([s.speed_mps for s in steps]),
            average_ttc_s=mean([s.ttc_s for s in steps]),
            lane_change_action_ratio=mean([float(s.lane_change_action) for s in steps]),
            lane_change_ratio=mean([float(s.lane_changed) for s in steps]),
            lane_changes_per_min=(sum(s.lane_change_completed for s in steps) * 60.0 / (count * self._step_s)
                                  if count else math.nan),
            share_left=mean([float(s.lane_group == "left") for s in steps]),
            share_middle=mean([float(s.lane_group == "middle") for s in steps]),
            share_right=mean([float(s.lane_group == "right") for s in steps]),
            crashed=any(s.crashed for s in steps),
        )


# --------------------------------------------------------------------------
# Success criteria (paper appendix D.1, Table 10)
# --------------------------------------------------------------------------

SUCCESS_THRESHOLDS: dict[str, dict[str, tuple[float, float]]] = {
    # Average forward speed [m/s]: within 2.5 m/s of the Speed term's target
    # speed (20, 25, 30 m/s); Table 3 measured 19.6 / 24.2 / 28.9.
    "speed": {"low": (17.5, 22.5), "mid": (22.5, 27.5), "high": (27.5, 32.5)},
    # Average TTC to the vehicle ahead [s], capped at the 10 s horizon.
    "ttc": {"low": (0.0, 7.5), "mid": (6.0, 9.0), "high": (8.5, 10.0)},
    # Completed lane changes per minute. A 40 s episode's rate is a multiple of 1.5
    # (one change), so the ranges fall between those values: "low" allows one change
    # (to reach a lane the style asks for), "mid" two or three, "high" four or more.
    # v1's intervals (10 s at 0.5, 2.5 s at 1) allow up to 6 and 24 per minute.
    "change_lane": {"low": (0.0, 1.5), "mid": (3.0, 5.25), "high": (6.0, math.inf)},
    # Share of steps in the asked-for lane group: (threshold, 1]. The middle
    # group holds two of the four lanes, so it asks for more.
    "lane_left": {"on": (0.5, 1.0)},
    "lane_middle": {"on": (0.75, 1.0)},
    "lane_right": {"on": (0.5, 1.0)},
}
"""Every success threshold of Table 10: criterion -> level -> inclusive [low, high] range of its metric."""


def float_level(degree: float) -> str:
    """The Table 10 level of a Float style parameter: nearest of 0 (low), 0.5 (mid), 1 (high)."""
    degree = float(degree)
    if not 0.0 <= degree <= 1.0:
        raise ValueError(f"a Float style parameter is in [0, 1], got {degree}")
    if degree < 0.25:
        return "low"
    if degree > 0.75:
        return "high"
    return "mid"


def _within(value: float, criterion: str, level: str) -> bool:
    low, high = SUCCESS_THRESHOLDS[criterion][level]
    return low <= value <= high


def speed_success(metrics: EpisodeMetrics, degree: float) -> bool:
    """Table 10: the average speed falls within the target range of ``degree``; no crash."""
    return not metrics.crashed and _within(metrics.average_speed_mps, "speed", float_level(degree))


def ttc_success(metrics: EpisodeMetrics, degree: float) -> bool:
    """Table 10: the average TTC falls within the target range of ``degree``; no crash."""
    return not metrics.crashed and _within(metrics.average_ttc_s, "ttc", float_level(degree))


def change_lane_success(metrics: EpisodeMetrics, degree: float) -> bool:
    """Table 10: the completed lane changes per minute fall within the target range of ``degree``; no crash."""
    return not metrics.crashed and _within(metrics.lane_changes_per_min, "change_lane", float_level(degree))


def lane_success(metrics: EpisodeMetrics, option: str) -> bool:
    """Table 10: the share of time in the lane group of ``option`` exceeds its threshold; no crash."""
    groups = {param: group for group, param in LANE_OPTIONS.items()}
    if option not in groups:
        raise ValueError(f"unknown lane option {option!r}; expected one of {', '.join(groups)}")
    low, high = SUCCESS_THRESHOLDS[option]["on"]
    share = metrics.share(groups[option])
    return not metrics.crashed and low < share <= high


def evaluate_success(metrics: EpisodeMetrics, targets: Mapping[str, float]) -> dict[str, bool]:
    """Judge each meta-behaviour an instruction specifies.

    ``targets`` names the style parameters the instruction set (appendix D.2:
    the others are left at their neutral values and not judged). A Bool
    parameter at 0 asks for nothing and is not judged.
    """
    judged: dict[str, bool] = {}
    for name, value in targets.items():
        param = HIGHWAY.param(name)  # raises ValueError for an unknown name
        if param.kind is StyleKind.BOOL:
            if float(value) not in (0.0, 1.0):
                raise ValueError(f"style parameter {name!r} = {value} must be 0 or 1 (Bool)")
            if float(value) == 1.0:
                judged[name] = lane_success(metrics, name)
        elif name == "speed":
            judged[name] = speed_success(metrics, value)
        elif name == "ttc":
            judged[name] = ttc_success(metrics, value)
        elif name == "change_lane":
            judged[name] = change_lane_success(metrics, value)
        else:  # pragma: no cover - guards a HIGHWAY spec that grew a parameter
            raise ValueError(f"no success criterion for style parameter {name!r}")
    return judged


def instruction_succeeded(metrics: EpisodeMetrics, targets: Mapping[str, float]) -> bool:
    """An instruction succeeded when every meta-behaviour it names met its criterion (D.1), without a crash."""
    return not metrics.crashed and all(evaluate_success(metrics, targets).values())
