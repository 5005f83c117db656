"""What the console page draws, read from a running env as positions (JSON), not video frames.

:func:`scene_reader` picks the reader from what the env offers, checked once up
front: a football env's raw engine observation (``env.raw_observation()``) gives
the pitch, the highway env's simulation (``env.inner.sim``) gives the road.
"""

from __future__ import annotations

from typing import Any, Callable

SceneReader = Callable[[Any], dict]
"""``reader(env)``: the scene now, as plain JSON."""

ROAD_BEHIND_M = 30.0
"""Road shown behind the ego car."""
ROAD_AHEAD_M = 90.0
"""Road shown ahead of it."""


def scene_reader(env: Any) -> SceneReader:
    """The reader for ``env``; a ValueError when the console cannot draw it."""
    if callable(getattr(env, "raw_observation", None)) and callable(getattr(env, "team_side", None)):
        return football_scene
    if getattr(getattr(env, "inner", None), "sim", None) is not None:
        return road_scene
    raise ValueError(f"the console cannot draw a {type(env).__name__}: it draws football envs "
                     "(raw_observation) and the highway env (inner.sim)")


def _points(array: Any) -> list[list[float]]:
    return [[round(float(x), 3), round(float(y), 3)] for x, y in array]


def football_scene(env: Any) -> dict:
    """The pitch in the engine's coordinates (x in [-1, 1] left to right, y in [-0.42, 0.42] top to bottom)."""
    raw = env.raw_observation()
    owner_team = int(raw["ball_owned_team"])
    return {
        "kind": "pitch",
        "sides": {"left": _team_on(env, "left"), "right": _team_on(env, "right")},
        "left": _points(raw["left_team"]),
        "right": _points(raw["right_team"]),
        "ball": [round(float(v), 3) for v in raw["ball"]],
        "score": [int(v) for v in raw["score"]],
        "steps_left": int(raw["steps_left"]),
        "owner": None if owner_team < 0 else ["left", "right"][owner_team],
        "controlled": [int(i) for i in raw.get("left_agent_controlled_player", [])],
    }


def _team_on(env: Any, side: str) -> str:
    return next(team for team in ("team_0", "team_1") if env.team_side(team) == side)


def road_scene(env: Any) -> dict:
    """The road around the ego car: lane centres (m) and the cars within view, x relative to the ego's."""
    sim = env.inner.sim
    ego = sim.vehicle
    ego_x = float(ego.position[0])
    lanes = sorted(float(lane.start[1]) for lane in sim.road.network.lanes_list())
    cars = []
    for vehicle in sim.road.vehicles:
        dx = float(vehicle.position[0]) - ego_x
        if -ROAD_BEHIND_M - 10 <= dx <= ROAD_AHEAD_M + 10:
            cars.append([round(dx, 2), round(float(vehicle.position[1]), 2), round(float(vehicle.heading), 3),
                         float(vehicle.LENGTH), float(vehicle.WIDTH), int(vehicle is ego), int(bool(vehicle.crashed))])
    return {
        "kind": "road",
        "lanes": lanes,
        "lane_width": float(sim.road.network.lanes_list()[0].width),
        "ego_x": round(ego_x, 2),
        "speed_mps": round(float(ego.speed), 2),
        "behind_m": ROAD_BEHIND_M,
        "ahead_m": ROAD_AHEAD_M,
        "cars": cars,
    }
