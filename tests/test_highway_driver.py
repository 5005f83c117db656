"""The scripted style driver (envs.highway.driver): its decisions on hand-placed traffic, and its drives."""

from __future__ import annotations

import numpy as np
import pytest

from envs.highway.driver import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, SLOWER, DriverSettings, StyleDriver
from envs.highway.style_env_v1 import HighwayStyleConfigV1
from envs.highway.style_env_v2 import HighwayStyleEnvV2
from envs.styles import HIGHWAY


def _road(style, placements, ego_speed=25.0):
    """An episode with ``style`` whose only other vehicles sit where ``placements`` says:
    (lane offset, metres ahead centre to centre, speed). Seed 0 starts the ego in lane 3, the rightmost."""
    env = HighwayStyleEnvV2(HighwayStyleConfigV1(vehicles_count=max(len(placements), 1)))
    env.reset(seed=0, options={"style": style})
    road, ego = env.sim.road, env.sim.vehicle
    ego.speed, ego.heading = ego_speed, 0.0
    ego.speed_index = ego.speed_to_index(ego_speed)
    ego.target_speed = ego.index_to_speed(ego.speed_index)
    lane = ego.lane_index[2]
    others = [v for v in road.vehicles if v is not ego]
    for vehicle, (offset, ahead, speed) in zip(others, placements):
        vehicle.position = np.array([ego.position[0] + ahead, 4.0 * (lane + offset)])
        vehicle.speed, vehicle.heading = speed, 0.0
        vehicle.lane_index = ego.lane_index[:2] + (lane + offset,)
        vehicle.target_lane_index = vehicle.lane_index
    for vehicle in others[len(placements):]:  # out of the way, far behind
        vehicle.position = np.array([ego.position[0] - 400.0, 4.0 * lane])
    assert lane == 3
    return env


FAST = {"speed": 1.0, "change_lane": 0.5}
# At an episode's first step no change is allowed yet (the least intervals count from the start): these
# settings let the decisions below happen at once.
NOW = DriverSettings(settle_s=0.0, fast_interval_s=0.0)


def test_a_clear_road_speeds_up_to_the_asked_speed_and_a_slow_style_slows_down():
    assert StyleDriver().act(_road(FAST, [])) == FASTER
    assert StyleDriver().act(_road({"speed": 0.5}, [], ego_speed=25.0)) == IDLE
    assert StyleDriver().act(_road({"speed": 0.0}, [], ego_speed=25.0)) == SLOWER


def test_a_slow_car_close_ahead_is_overtaken_where_the_next_lane_is_clear():
    # 20 m/s, 25 m ahead (20 m bumper to bumper): 5 m/s slower than the ego, 4 s to collision.
    assert StyleDriver(NOW).act(_road(FAST, [(0, 25.0, 20.0)])) == LANE_LEFT


def test_no_overtaking_into_a_lane_where_a_faster_car_comes_from_behind():
    # The left lane has a car 10 m behind closing at 5 m/s: under the 5 m + 1.5 s x 5 m/s margin.
    action = StyleDriver(NOW).act(_road(FAST, [(0, 25.0, 20.0), (-1, -15.0, 30.0)]))
    assert action not in (LANE_LEFT, LANE_RIGHT)
    # 8 m bumper to bumper, under the 8 m braking gap: brake.
    assert StyleDriver(NOW).act(_road(FAST, [(0, 12.0, 20.0), (-1, -15.0, 30.0)])) == SLOWER


def test_a_low_change_lane_follows_instead_of_overtaking():
    # 22 m/s: slower than asked, but not slower than the lowest target speed (20 m/s), from which it would escape.
    action = StyleDriver(NOW).act(_road({"speed": 1.0, "change_lane": 0.0}, [(0, 25.0, 22.0)]))
    assert action not in (LANE_LEFT, LANE_RIGHT)


def test_an_asked_lane_group_is_reached_when_the_next_lane_is_safe():
    assert StyleDriver(NOW).act(_road({"lane_left": 1}, [])) == LANE_LEFT
    assert StyleDriver(NOW).act(_road({"lane_middle": 1}, [])) == LANE_LEFT
    assert StyleDriver(NOW).act(_road({"lane_right": 1}, [])) not in (LANE_LEFT, LANE_RIGHT)
    # A car alongside in the next lane blocks the move.
    assert StyleDriver(NOW).act(_road({"lane_left": 1}, [(-1, 2.0, 25.0)])) != LANE_LEFT


def test_a_high_ttc_does_not_close_on_the_car_ahead():
    # 40 m ahead at 20 m/s: no braking margin is hit, but a high TTC keeps its distance.
    style = {"speed": 1.0, "ttc": 1.0, "change_lane": 0.0}
    assert StyleDriver().act(_road(style, [(0, 45.0, 20.0)])) == SLOWER
    style = {"speed": 1.0, "ttc": 0.0, "change_lane": 0.0}
    assert StyleDriver().act(_road(style, [(0, 45.0, 20.0)])) != SLOWER


@pytest.mark.parametrize("speed, low, high", [(0.0, 19.0, 22.5), (1.0, 26.5, 31.0)])
def test_the_driver_follows_speed_among_the_paper_traffic(speed, low, high):
    """Two 40-s drives among highway-v0's 50 vehicles (seeds fixed): no crash, and their mean speed within
    ``low``-``high`` (Table 10: at most 22.5 m/s at Speed 0, at least 27.5 at Speed 1 in each episode)."""
    env = HighwayStyleEnvV2()
    speeds = []
    for seed in (7000, 7001):
        driver = StyleDriver()
        env.reset(seed=seed, options={"style": HIGHWAY.to_vector({"speed": speed}, fill_neutral=True)})
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(driver.act(env))
            done = terminated or truncated
        metrics = env.episode_metrics()
        assert not metrics.crashed
        speeds.append(metrics.average_speed_mps)
    assert low <= np.mean(speeds) <= high
