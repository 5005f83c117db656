"""lcmsp/HighwayStyle-v2: v1 plus the lane-gap features, checked on hand-placed traffic and against v1."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401
from envs.highway.style_env_v1 import HighwayStyleConfigV1
from envs.highway.style_env_v2 import HighwayStyleEnvV2, lane_gaps
from envs.styles import HIGHWAY

IDLE, FASTER = 1, 3
GAPS = slice(66, 81)  # after the 64 Kinematics values and v1's two time features


def test_registered_v2_passes_check_env_and_is_v1_with_15_more_features():
    v2 = gym.make("lcmsp/HighwayStyle-v2").unwrapped
    with pytest.warns(UserWarning):  # the raw heading feature is unbounded, which check_env flags
        check_env(v2, skip_render_check=True)
    v1 = gym.make("lcmsp/HighwayStyle-v1").unwrapped
    style = {"speed": 1.0, "lane_left": 1}
    a, _ = v1.reset(seed=3, options={"style": style})
    b, _ = v2.reset(seed=3, options={"style": style})
    assert b.shape == (8 * 8 + 2 + 15 + 6,)
    for action in [FASTER] * 3 + [IDLE] * 30:
        assert np.array_equal(b[:66], a[:66]) and np.array_equal(b[81:], a[66:])
        assert v2.observation_space.contains(b)
        a, reward_a, done_a, _, info_a = v1.step(action)
        b, reward_b, done_b, _, info_b = v2.step(action)
        assert (reward_b, done_b, info_b["reward_terms"]) == (reward_a, done_a, info_a["reward_terms"])
        if done_a:
            break
    assert b[81:].tolist() == HIGHWAY.coerce(style).tolist()


def _road_with(placements):
    """An episode whose only other vehicles sit where ``placements`` says: (lane offset, metres ahead, speed)."""
    env = HighwayStyleEnvV2(HighwayStyleConfigV1(vehicles_count=len(placements)))
    env.reset(seed=0)
    road, ego = env.sim.road, env.sim.vehicle
    ego.speed, ego.heading = 25.0, 0.0
    lane = ego.lane_index[2]
    for vehicle, (offset, ahead, speed) in zip([v for v in road.vehicles if v is not ego], placements):
        vehicle.position = np.array([ego.position[0] + ahead, 4.0 * (lane + offset)])
        vehicle.speed, vehicle.heading = speed, 0.0
        vehicle.lane_index = ego.lane_index[:2] + (lane + offset,)
    return env, road, ego, lane


def test_gaps_and_closing_speeds_of_hand_placed_vehicles():
    # Seed 0 starts the ego in the rightmost lane (3): the right lane is off the road.
    env, road, ego, lane = _road_with([(0, 30.0, 20.0), (-1, -20.0, 30.0), (-1, 55.0, 25.0)])
    assert lane == 3
    gaps = lane_gaps(road, ego, 4).reshape(3, 5)
    left, own, right = gaps
    assert own.tolist() == pytest.approx([1.0, 0.25, 0.5, 1.0, 0.0])  # 30 m centre to centre, 5 m cars; 5 m/s slower
    assert left.tolist() == pytest.approx([1.0, 0.50, 0.0, 0.15, 0.5])  # ahead at our speed; behind, 5 m/s faster
    assert right.tolist() == [0.0] * 5  # no lane there: blocked
    obs = env.step(IDLE)[0]
    assert obs[GAPS].reshape(3, 5)[0, 0] == 1.0 and obs[GAPS].reshape(3, 5)[2].tolist() == [0.0] * 5


def test_a_vehicle_alongside_blocks_its_lane_and_far_or_missing_ones_read_as_open():
    env, road, ego, lane = _road_with([(-1, 0.0, 25.0), (0, 500.0, 25.0)])
    left, own, _ = lane_gaps(road, ego, 4).reshape(3, 5)
    assert left[1] == 0.0  # alongside counts as ahead, with no gap
    assert own.tolist() == [1.0, 1.0, 0.0, 1.0, 0.0]  # 500 m ahead is beyond the range; nobody behind
