"""lcmsp/HighwayStyle-v5: the shield steers away from a car it cannot brake behind, and v5 against v4."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from envs.highway.shield import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, SLOWER, SafetyShield, ShieldSettings
from envs.highway.style_env_v4 import HighwayStyleConfigV4, HighwayStyleEnvV4
from envs.highway.style_env_v5 import HighwayStyleConfigV5, HighwayStyleEnvV5
from envs.scenarios import get_scenario

STEER = SafetyShield(ShieldSettings(steer=True))


def _road_with(placements, env_class=HighwayStyleEnvV5, ego_lane=3, ego_speed=20.0):
    """An episode whose only other vehicles sit where ``placements`` says: (lane offset, metres ahead, speed),
    the ego in ``ego_lane`` at ``ego_speed`` (its slowest target speed is 20 m/s). Seed 0 starts it in lane 3."""
    config = (HighwayStyleConfigV5 if env_class is HighwayStyleEnvV5 else HighwayStyleConfigV4)(
        vehicles_count=len(placements))
    env = env_class(config)
    env.reset(seed=0)
    road, ego = env.sim.road, env.sim.vehicle
    assert ego.lane_index[2] == 3
    ego.lane_index = ego.target_lane_index = ego.lane_index[:2] + (ego_lane,)
    ego.position = np.array([ego.position[0], 4.0 * ego_lane])
    ego.speed, ego.heading = ego_speed, 0.0
    ego.speed_index = ego.speed_to_index(ego_speed)
    ego.target_speed = ego.index_to_speed(ego.speed_index)
    for vehicle, (offset, ahead, speed) in zip([v for v in road.vehicles if v is not ego], placements):
        lane = ego_lane + offset
        vehicle.position = np.array([ego.position[0] + ahead, 4.0 * lane])
        vehicle.speed, vehicle.heading = speed, 0.0
        vehicle.target_speed, vehicle.enable_lane_change = speed, False  # it keeps its speed and its lane
        vehicle.lane_index = vehicle.target_lane_index = ego.lane_index[:2] + (lane,)
    return env, road, ego


def _filtered(placements, action, shield=STEER, **ego):
    env, road, ego_vehicle = _road_with(placements, **ego)
    try:
        return shield.filter(road, ego_vehicle, 4, action)
    finally:
        env.close()


def test_a_car_slower_than_the_ego_can_drive_sends_it_into_the_open_lane():
    # 17 m/s, 12 m ahead (7 m bumper to bumper, inside the 8 m braking gap): braking to 20 m/s cannot keep
    # clear of it.
    slow_ahead = [(0, 12.0, 17.0), (-1, 300.0, 25.0)]
    for action in (IDLE, SLOWER, FASTER, LANE_RIGHT):  # lane 3 has no lane to its right
        assert _filtered(slow_ahead, action) == LANE_LEFT
    # Without steering (v3's and v4's shield) the same car is only braked for.
    assert _filtered(slow_ahead, IDLE, shield=SafetyShield()) == SLOWER
    # The left lane closed by a car alongside: nothing to steer into, so it brakes.
    assert _filtered([(0, 12.0, 17.0), (-1, 0.0, 20.0)], IDLE) == SLOWER


def test_it_steers_only_where_braking_cannot_help_and_only_once_the_car_is_near():
    # 22 m/s ahead is faster than the ego's slowest speed: braking works, inside the margins it brakes.
    assert _filtered([(0, 12.0, 22.0), (-1, 300.0, 25.0)], IDLE, ego_speed=25.0) == SLOWER
    # 17 m/s but 45 m ahead at 20 m/s: a 40 m gap and 13 s to collision, outside 15 m and 4 s.
    assert _filtered([(0, 45.0, 17.0), (-1, 300.0, 25.0)], IDLE) == IDLE
    # 30 m ahead (25 m gap), closing at 8 m/s from 25 m/s: 3.1 s to collision, inside 4 s.
    assert _filtered([(0, 30.0, 17.0), (-1, 300.0, 25.0)], IDLE, ego_speed=25.0) == LANE_LEFT


def test_between_two_open_lanes_it_takes_the_one_with_more_room_then_the_asked_side():
    # The ego in lane 2: the left lane's car 40 m ahead, the right lane's 80 m.
    lanes = [(0, 15.0, 17.0), (-1, 40.0, 20.0), (1, 80.0, 20.0)]
    assert _filtered(lanes, IDLE, ego_lane=2) == LANE_RIGHT
    even = [(0, 15.0, 17.0), (-1, 300.0, 25.0), (1, 300.0, 25.0)]
    assert _filtered(even, LANE_RIGHT, ego_lane=2) == LANE_RIGHT  # an asked safe change passes anyway
    assert _filtered(even, SLOWER, ego_lane=2) == LANE_LEFT  # equal room, nothing asked: the left


def test_no_second_change_while_one_is_under_way():
    env, road, ego = _road_with([(0, 12.0, 17.0), (-1, 300.0, 25.0)])
    try:
        ego.target_lane_index = ego.lane_index[:2] + (2,)  # already moving left
        assert STEER.filter(road, ego, 4, IDLE) == SLOWER
    finally:
        env.close()


def test_v4_follows_the_slow_car_into_a_crash_where_v5_changes_lanes():
    placements = [(0, 25.0, 17.0), (-1, 300.0, 25.0)]
    v4, _, _ = _road_with(placements, HighwayStyleEnvV4)
    v5, _, _ = _road_with(placements, HighwayStyleEnvV5)
    crashed_v4 = any(v4.step(SLOWER)[2] for _ in range(80))
    taken = []
    for _ in range(80):
        _, _, terminated, _, info = v5.step(SLOWER)
        taken.append(info["action_taken"])
        assert not terminated, "the steering shield should have left the slow car's lane"
    assert crashed_v4, "pressing SLOWER at 20 m/s behind a 17 m/s car crashes without steering"
    assert LANE_LEFT in taken and v5.sim.vehicle.lane_index[2] == 2
    assert v5.shield_overrides == sum(a != SLOWER for a in taken) > 0
    v4.close(), v5.close()


def test_registered_v5_drives_as_v4_until_the_shield_steers():
    v4 = gym.make("lcmsp/HighwayStyle-v4").unwrapped
    v5 = gym.make("lcmsp/HighwayStyle-v5").unwrapped
    style = {"speed": 1.0, "lane_right": 1.0}
    a, _ = v4.reset(seed=3, options={"style": style})
    b, _ = v5.reset(seed=3, options={"style": style})
    assert np.array_equal(a, b) and v5.reward_term_names == v4.reward_term_names
    steps = 0
    for action in [FASTER] * 20 + [IDLE, SLOWER] * 20:
        a, reward_a, done_a, cut_a, info_a = v4.step(action)
        b, reward_b, done_b, cut_b, info_b = v5.step(action)
        if info_b["action_taken"] != info_a["action_taken"]:
            break
        assert np.array_equal(a, b) and info_a["reward_terms"] == info_b["reward_terms"]
        assert reward_a == pytest.approx(reward_b)
        steps += 1
        if done_b or cut_b:
            break
    assert steps >= 20
    v4.close(), v5.close()


def test_the_scenario_offers_v5_and_refuses_another_config():
    assert 5 in get_scenario("highway").versions
    assert HighwayStyleConfigV5().shield.steer and not HighwayStyleConfigV4().shield.steer
    with pytest.raises(ValueError, match="HighwayStyleConfigV5"):
        HighwayStyleEnvV5(HighwayStyleConfigV4())
