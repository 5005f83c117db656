"""highway-env's highway task, simulated faster but step for step the same.

A profile of stock ``highway-v0`` at the paper's setting (4 lanes, 50 vehicles,
10 Hz) puts half of a step in the other vehicles' IDM/MOBIL logic, most of it in
:meth:`Road.neighbour_vehicles` (every vehicle scans every vehicle, several times
a frame), a quarter in the pandas-based Kinematics observation and about 15 % in
the all-pairs collision checks (see ``docs/highway.md``). This module replaces
those searches and two lane-geometry helpers, and nothing else:

* :class:`IndexedRoad` answers neighbour queries during the act phase from a
  per-lane sorted index (``bisect`` instead of a scan), and runs the stock
  collision check only on the pairs that a vectorised distance test cannot rule
  out;
* :class:`FastKinematicObservation` builds the Kinematics observation with
  numpy instead of a DataFrame;
* :class:`AxisLane` and :class:`StraightRoadNetwork` compute lane coordinates
  and a position's closest lane with plain float arithmetic instead of numpy
  scalars (exact on lanes along the x axis).

Vehicle models, their dynamics and the collision geometry stay highway-env's own
code; the replacements reproduce the stock selection rules, tie-breaking
included, so the same seed and actions give the same trajectories bit for bit
(``tests/test_highway_env.py`` checks it against stock highway-env). Nothing
here patches highway-env: stock classes keep their behaviour in the same process.

The pruning assumes straight lanes along the x axis, which is what
``highway-v0`` builds; :class:`IndexedRoad` refuses any other network up front.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from typing import Any, Sequence

import numpy as np

try:
    import pandas as pd
    from highway_env import utils
    from highway_env.envs.common.observation import KinematicObservation
    from highway_env.envs.highway_env import HighwayEnv
    from highway_env.road.lane import AbstractLane, StraightLane
    from highway_env.road.road import LaneIndex, Road, RoadNetwork
    from highway_env.vehicle.kinematics import Vehicle
    from highway_env.vehicle.objects import Landmark, RoadObject
except ImportError as error:  # pragma: no cover - depends on the installed extras
    raise ImportError(
        "envs.highway needs highway-env; install the 'highway' extra: pip install -e '.[highway]'"
    ) from error

# Stock `Road.neighbour_vehicles` counts a vehicle as on a lane within this
# lateral margin [m] beyond the half-width.
_NEIGHBOUR_LANE_MARGIN = 1.0
# Slack [m] added to the collision pre-filter so that rounding in the vectorised
# distances can only add candidate pairs, never drop one the stock test keeps.
_COLLISION_SLACK_M = 1e-6
# Features that FastKinematicObservation computes; any other feature, or an
# option it does not implement, falls back to the stock observation.
_FAST_FEATURES = frozenset({"presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h"})
# Features the stock observation makes relative to the observer.
_RELATIVE_FEATURES = ("x", "y", "vx", "vy")


def _is_axis_lane(lane: AbstractLane) -> bool:
    """A straight lane running along +x, where lane coordinates are exact differences."""
    return (
        isinstance(lane, StraightLane)
        and float(lane.direction[0]) == 1.0
        and float(lane.direction[1]) == 0.0
    )


class AxisLane(StraightLane):
    """A straight lane along +x whose lane coordinates are computed without numpy.

    On such a lane the stock ``local_coordinates`` (two numpy dot products with
    the unit vectors (1, 0) and (0, 1)) reduces exactly to the differences
    computed here; only the sign of a zero lateral offset can differ, and every
    user of it (steering, lane tests, distances) is blind to that sign.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if not _is_axis_lane(self):
            raise ValueError(f"AxisLane must run along +x, got direction {self.direction.tolist()}")
        self._start_x, self._start_y = float(self.start[0]), float(self.start[1])

    @classmethod
    def from_lane(cls, lane: StraightLane) -> AxisLane:
        """The same lane (geometry, line types, speed limit) as an AxisLane."""
        return cls(lane.start, lane.end, width=lane.width, line_types=lane.line_types,
                   forbidden=lane.forbidden, speed_limit=lane.speed_limit, priority=lane.priority)

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        return float(position[0]) - self._start_x, float(position[1]) - self._start_y


def highway_network(lanes_count: int, speed_limit: float = 30.0) -> StraightRoadNetwork:
    """highway-v0's road (stock ``straight_road_network``) with its lanes as :class:`AxisLane`."""
    network = RoadNetwork.straight_road_network(lanes_count, speed_limit=speed_limit)
    axis_network = StraightRoadNetwork()
    for _from, to_dict in network.graph.items():
        for _to, lanes in to_dict.items():
            for lane in lanes:
                axis_network.add_lane(_from, _to, AxisLane.from_lane(lane))
    return axis_network


class StraightRoadNetwork(RoadNetwork):
    """A road network whose closest-lane search avoids numpy scalars on x-aligned lanes.

    :meth:`get_closest_lane_index` runs once per vehicle per frame. The stock
    version evaluates ``distance_with_heading`` lane by lane with numpy scalar
    operations; this one evaluates the same sums, in the same order, on Python
    floats (both are IEEE doubles, so the distances and the first-minimum choice
    are identical). A network with any other kind of lane uses the stock method.
    """

    def __init__(self) -> None:
        super().__init__()
        self._axis_lanes: list[tuple[LaneIndex, float, float, float, float]] | None = None

    def add_lane(self, _from: str, _to: str, lane: AbstractLane) -> None:
        super().add_lane(_from, _to, lane)
        self._axis_lanes = None

    def _lane_table(self) -> list[tuple[LaneIndex, float, float, float, float]] | None:
        """(index, start x, start y, length, heading) of every lane, or None if one is not x-aligned."""
        if self._axis_lanes is None:
            table = []
            for _from, to_dict in self.graph.items():
                for _to, lanes in to_dict.items():
                    for _id, lane in enumerate(lanes):
                        if not _is_axis_lane(lane):
                            return None
                        table.append(((_from, _to, _id), float(lane.start[0]), float(lane.start[1]),
                                      float(lane.length), float(lane.heading)))
            self._axis_lanes = table
        return self._axis_lanes

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None) -> LaneIndex:
        table = self._lane_table()
        if not table:
            return super().get_closest_lane_index(position, heading)
        px, py = float(position[0]), float(position[1])
        best_index, best_distance = None, math.inf
        for index, start_x, start_y, length, lane_heading in table:
            # Lane coordinates of an x-aligned lane are plain differences.
            s = px - start_x
            distance = abs(py - start_y) + max(s - length, 0.0) + max(0.0 - s, 0.0)
            if heading is not None:
                distance += abs(utils.wrap_to_pi(float(heading) - lane_heading))
            # Strict `<` keeps the first minimum, as `np.argmin` does.
            if best_index is None or distance < best_distance:
                best_index, best_distance = index, distance
        return best_index


class NeighbourIndex:
    """Where every road object sits on every lane of an x-aligned road, frozen at construction.

    Positions do not change while vehicles decide their actions, so one numpy
    pass over all objects per act phase replaces the per-query scans of
    :meth:`Road.neighbour_vehicles`. Valid until any object moves.
    """

    def __init__(self, road: Road) -> None:
        self.items = [o for o in road.vehicles + road.objects if not isinstance(o, Landmark)]
        self.row = {id(o): k for k, o in enumerate(self.items)}
        positions = np.array([o.position for o in self.items], dtype=np.float64).reshape(-1, 2)
        self.s_by_lane: dict[int, list[float]] = {}
        self.sorted_by_lane: dict[int, tuple[list[float], list[RoadObject]]] = {}
        for lane in road.network.lanes_list():
            s = positions[:, 0] - lane.start[0]
            lateral = positions[:, 1] - lane.start[1]
            # The stock `lane.on_lane(..., margin=1)` test.
            on_lane = (
                (np.abs(lateral) <= lane.width / 2 + _NEIGHBOUR_LANE_MARGIN)
                & (s >= -AbstractLane.VEHICLE_LENGTH)
                & (s < lane.length + AbstractLane.VEHICLE_LENGTH)
            )
            members = np.flatnonzero(on_lane)
            # A stable sort keeps list order among equal coordinates, which the
            # tie rules of `neighbours` rely on.
            order = members[np.argsort(s[members], kind="stable")]
            self.s_by_lane[id(lane)] = s.tolist()
            self.sorted_by_lane[id(lane)] = (s[order].tolist(), [self.items[k] for k in order])

    def neighbours(self, road: Road, vehicle: RoadObject, lane_index: LaneIndex) -> tuple[Any, Any]:
        """The stock (front, rear) answer: nearest objects ahead (s_v >= s) and behind (s_v < s)."""
        lane = road.network.get_lane(lane_index)
        row = self.row.get(id(vehicle))
        if row is None:
            s = lane.local_coordinates(vehicle.position)[0]
        else:
            s = self.s_by_lane[id(lane)][row]
        s_sorted, members = self.sorted_by_lane[id(lane)]
        count = len(s_sorted)
        first_ahead = bisect_left(s_sorted, s)

        # Front: the smallest s_v >= s. The stock scan keeps the *last* object in
        # list order among equal s_v (it updates on `<=`); the vehicle itself is skipped.
        front = None
        k = first_ahead
        while k < count and members[k] is vehicle:
            k += 1
        if k < count:
            front_s = s_sorted[k]
            while k < count and s_sorted[k] == front_s:
                if members[k] is not vehicle:
                    front = members[k]
                k += 1

        # Rear: the largest s_v < s; the stock scan keeps the *first* in list
        # order among equal s_v (it updates on a strict `>`).
        rear = None
        if first_ahead > 0:
            k = first_ahead - 1
            rear_s = s_sorted[k]
            while k > 0 and s_sorted[k - 1] == rear_s:
                k -= 1
            rear = members[k]
        return front, rear


class IndexedRoad(Road):
    """A :class:`Road` whose neighbour and collision searches prune by lane and distance.

    Only valid on networks of straight lanes along the x axis (``highway-v0``'s
    road); anything else is refused at construction.
    """

    def __init__(self, network: RoadNetwork, *args: Any, **kwargs: Any) -> None:
        lanes = network.lanes_list()
        if not lanes or not all(_is_axis_lane(lane) for lane in lanes):
            raise ValueError("IndexedRoad needs a network of straight lanes along the x axis (the highway road)")
        super().__init__(network, *args, **kwargs)
        self._index: NeighbourIndex | None = None

    def act(self) -> None:
        """Decide every vehicle's action, with neighbour queries served from a frozen index."""
        self._index = NeighbourIndex(self)
        try:
            super().act()
        finally:
            # Outside the act phase positions may move (stepping, tests placing
            # vehicles by hand), so queries then go through the stock scan.
            self._index = None

    def neighbour_vehicles(self, vehicle: RoadObject, lane_index: LaneIndex = None) -> tuple[Any, Any]:
        """The stock (front, rear) neighbours; from the index inside :meth:`act`, by the stock scan elsewhere."""
        if self._index is None or self.neighbour_vehicles_connected_lanes:
            return super().neighbour_vehicles(vehicle, lane_index)
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        return self._index.neighbours(self, vehicle, lane_index)

    def step(self, dt: float) -> None:
        """Step every vehicle, then run stock collision checks on the pairs that can touch."""
        if self.objects:
            # Obstacles interleave with the vehicle pairs in the stock order; the
            # highway task has none, so keep the stock loop for that case.
            super().step(dt)
            return
        for vehicle in self.vehicles:
            vehicle.step(dt)
        for i, j in collision_candidates(self.vehicles, dt):
            self.vehicles[i].handle_collisions(self.vehicles[j], dt)


def collision_candidates(vehicles: Sequence[RoadObject], dt: float) -> list[tuple[int, int]]:
    """Pairs (i < j, in the stock loop order) that pass the stock pre-check within a slack.

    The stock ``_is_colliding`` first rejects a pair when the centre distance
    exceeds the half-diagonals plus the first vehicle's travel in ``dt``; those
    pairs have no effect, so only the others need the exact polygon test.
    """
    count = len(vehicles)
    if count < 2:
        return []
    positions = np.array([v.position for v in vehicles], dtype=np.float64)
    half_diagonals = np.array([v.diagonal for v in vehicles], dtype=np.float64) / 2
    reach = np.array([abs(v.speed) for v in vehicles], dtype=np.float64) * dt
    delta = positions[:, None, :] - positions[None, :, :]
    distance = np.sqrt(np.einsum("ijk,ijk->ij", delta, delta))
    limit = half_diagonals[:, None] + half_diagonals[None, :] + reach[:, None] + _COLLISION_SLACK_M
    rows, cols = np.nonzero(np.triu(distance <= limit, k=1))
    return list(zip(rows.tolist(), cols.tolist()))


class FastKinematicObservation(KinematicObservation):
    """The stock Kinematics observation, built with numpy instead of a DataFrame.

    It selects the same vehicles in the same order (within the perception
    distance, not behind the ego unless ``see_behind``, sorted by lane distance
    with ties in road order), takes each feature from the same vehicle
    properties and applies the stock ``lmap`` normalisation and clipping, so it
    equals the stock observation exactly. Configurations it does not cover
    (obstacles on the road, shuffled order, other features) use the stock code.
    """

    def observe(self) -> np.ndarray:
        road = self.env.road
        if (
            not road
            or road.objects
            or self.order != "sorted"
            or not set(self.features) <= _FAST_FEATURES
            or not _is_axis_lane(self.observer_vehicle.lane)
        ):
            return super().observe()
        ego = self.observer_vehicle
        ego_raw = _raw_features(ego)
        rows = [[ego_raw[name] for name in self.features]]
        others = [v for v in road.vehicles if v is not ego]
        if others and self.vehicles_count > 1:
            for vehicle in self._closest(ego, others):
                raw = _raw_features(vehicle)
                if not self.absolute:
                    for key in _RELATIVE_FEATURES:
                        raw[key] = raw[key] - ego_raw[key]
                rows.append([raw[name] for name in self.features])
        obs = np.array(rows, dtype=np.float64)
        if self.normalize:
            obs = self._normalize(obs)
        if obs.shape[0] < self.vehicles_count:
            obs = np.vstack([obs, np.zeros((self.vehicles_count - obs.shape[0], len(self.features)))])
        return obs.astype(self.space().dtype)

    def _closest(self, ego: Vehicle, others: list[Vehicle]) -> list[Vehicle]:
        """The stock ``close_objects_to`` selection, vectorised over the road."""
        positions = np.array([v.position for v in others], dtype=np.float64)
        delta = positions - ego.position
        distance = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        perception = self.env.PERCEPTION_DISTANCE
        # Rounding may differ from the stock norm in the last bit: settle the
        # few distances that close to the limit with the stock expression.
        borderline = np.flatnonzero(np.abs(distance - perception) <= 1e-9 * perception)
        for k in borderline.tolist():
            distance[k] = np.linalg.norm(others[k].position - ego.position)
        keep = distance < perception
        # `ego.lane_distance_to(v)` on an x-aligned lane is the x difference.
        lane_distance = positions[:, 0] - ego.position[0]
        if not self.see_behind:
            keep &= -2 * ego.LENGTH < lane_distance
        kept = np.flatnonzero(keep)
        order = kept[np.argsort(np.abs(lane_distance[kept]), kind="stable")]
        return [others[k] for k in order[: self.vehicles_count - 1].tolist()]

    def _normalize(self, obs: np.ndarray) -> np.ndarray:
        if not self.features_range:
            # The stock code fills in its default ranges on first use; let it,
            # on an empty frame, so that the ranges stay highway-env's.
            super().normalize_obs(pd.DataFrame(columns=self.features, dtype=np.float64))
        for feature, (low, high) in self.features_range.items():
            if feature in self.features:
                column = self.features.index(feature)
                obs[:, column] = utils.lmap(obs[:, column], [low, high], [-1, 1])
                if self.clip:
                    obs[:, column] = np.clip(obs[:, column], -1, 1)
        return obs


def _raw_features(vehicle: Vehicle) -> dict[str, float]:
    """One vehicle's unnormalised features, from the same properties as ``Vehicle.to_dict``."""
    velocity = vehicle.velocity
    direction = vehicle.direction
    return {
        "presence": 1.0,
        "x": vehicle.position[0],
        "y": vehicle.position[1],
        "vx": velocity[0],
        "vy": velocity[1],
        "heading": vehicle.heading,
        "cos_h": direction[0],
        "sin_h": direction[1],
    }


class AcceleratedHighwayEnv(HighwayEnv):
    """Stock ``highway-v0`` (same configuration keys, rewards, termination) on the accelerated parts.

    The road is an :class:`IndexedRoad` over a :class:`StraightRoadNetwork` of
    :class:`AxisLane` lanes, and a ``"Kinematics"`` observation is served by
    :class:`FastKinematicObservation`;
    everything else is the stock :class:`HighwayEnv`.
    """

    def _create_road(self) -> None:
        # Stock highway-v0 builds the same road with a 30 m/s speed limit.
        network = highway_network(self.config["lanes_count"], speed_limit=30)
        self.road = IndexedRoad(
            network,
            np_random=self.np_random,
            record_history=self.config["show_trajectories"],
            neighbour_vehicles_connected_lanes=self.config["neighbour_vehicles_connected_lanes"],
        )

    def define_spaces(self) -> None:
        super().define_spaces()
        observation_config = self.config["observation"]
        if observation_config["type"] == "Kinematics":
            self.observation_type = FastKinematicObservation(self, **observation_config)
            self.observation_space = self.observation_type.space()
