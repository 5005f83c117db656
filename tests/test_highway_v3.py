"""lcmsp/HighwayStyle-v3: the safety shield on hand-placed traffic, and v3 against v2."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401
from envs.highway.shield import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, SLOWER, SafetyShield
from envs.highway.style_env_v1 import HighwayStyleConfigV1
from envs.highway.style_env_v2 import HighwayStyleEnvV2
from envs.highway.style_env_v3 import HighwayStyleConfigV3, HighwayStyleEnvV3
from envs.scenarios import get_scenario
from marl.adapters import make_adapter


def _road_with(placements, env_class=HighwayStyleEnvV3, config=None):
    """An episode whose only other vehicles sit where ``placements`` says: (lane offset, metres ahead, speed).

    Seed 0 starts the ego in the rightmost lane (3), at 25 m/s here: there is no lane to its right.
    """
    config = config or (HighwayStyleConfigV3 if env_class is HighwayStyleEnvV3 else HighwayStyleConfigV1)(
        vehicles_count=len(placements))
    env = env_class(config)
    env.reset(seed=0)
    road, ego = env.sim.road, env.sim.vehicle
    ego.speed, ego.heading = 25.0, 0.0
    lane = ego.lane_index[2]
    assert lane == 3
    for vehicle, (offset, ahead, speed) in zip([v for v in road.vehicles if v is not ego], placements):
        vehicle.position = np.array([ego.position[0] + ahead, 4.0 * (lane + offset)])
        vehicle.speed, vehicle.heading = speed, 0.0
        vehicle.target_speed, vehicle.enable_lane_change = speed, False  # it keeps its speed and its lane
        vehicle.lane_index = vehicle.target_lane_index = ego.lane_index[:2] + (lane + offset,)
    return env, road, ego


def _filtered(placements, action):
    env, road, ego = _road_with(placements)
    try:
        return SafetyShield().filter(road, ego, 4, action)
    finally:
        env.close()


def test_a_lane_change_into_a_closing_gap_or_off_the_road_becomes_idle():
    # A car 11 m behind (bumper to bumper) in the left lane, 5 m/s faster: it needs 5 + 1.5 * 5 = 12.5 m.
    assert _filtered([(-1, -16.0, 30.0), (0, 300.0, 25.0)], LANE_LEFT) == IDLE
    assert _filtered([(-1, -25.0, 30.0), (0, 300.0, 25.0)], LANE_LEFT) == LANE_LEFT  # 20 m clears 12.5
    # A car alongside in the left lane: no gap ahead.
    assert _filtered([(-1, 0.0, 25.0)], LANE_LEFT) == IDLE
    assert _filtered([(-1, 300.0, 25.0)], LANE_RIGHT) == IDLE  # lane 3 is the rightmost


def test_inside_the_braking_margins_everything_but_an_escape_becomes_slower():
    # A car 12 m ahead (7 m bumper to bumper), 5 m/s slower: under the 8 m gap and the 1 s time to collision.
    close_ahead = [(0, 12.0, 20.0), (-1, 300.0, 25.0)]
    for action in (IDLE, FASTER, LANE_RIGHT):
        assert _filtered(close_ahead, action) == SLOWER
    assert _filtered(close_ahead, LANE_LEFT) == LANE_LEFT  # the open left lane: the escape is kept
    # 25 m ahead (20 m gap) at 20 m/s: TTC 4 s, outside the margins; IDLE stays IDLE.
    assert _filtered([(0, 25.0, 20.0)], IDLE) == IDLE


def test_speeding_up_needs_room_for_the_faster_speed():
    # At 25 m/s FASTER targets 30: it needs 8 + 0.5 * 30 + 1.0 * (30 - 25) = 28 m ahead of a car at 25 m/s.
    assert _filtered([(0, 30.0, 25.0)], FASTER) == IDLE  # a 25 m gap
    assert _filtered([(0, 40.0, 25.0)], FASTER) == FASTER  # a 35 m gap


def test_with_nothing_near_every_action_passes():
    for action in (LANE_LEFT, IDLE, FASTER, SLOWER):
        assert _filtered([(0, 300.0, 25.0)], action) == action


def test_registered_v3_passes_check_env_and_matches_v2_until_the_shield_acts():
    v3 = gym.make("lcmsp/HighwayStyle-v3").unwrapped
    with pytest.warns(UserWarning):  # the raw heading feature is unbounded, which check_env flags
        check_env(v3, skip_render_check=True)
    v2 = gym.make("lcmsp/HighwayStyle-v2").unwrapped
    a, _ = v2.reset(seed=4, options={"style": {"speed": 0.0}})
    b, info = v3.reset(seed=4, options={"style": {"speed": 0.0}})
    assert np.array_equal(a, b) and info["shield_overrides"] == 0
    for _ in range(40):  # IDLE at 25 m/s in light traffic: nothing for the shield to do
        a, reward_a, _, _, info_a = v2.step(IDLE)
        b, reward_b, _, _, info_b = v3.step(IDLE)
        if info_b["shielded"]:
            break
        assert np.array_equal(a, b)
        assert info_b["reward_terms"] == {**info_a["reward_terms"], "shield": 0.0}
        assert reward_b == pytest.approx(reward_a)
    assert info_b["action_taken"] == IDLE or info_b["shielded"]


def test_an_override_is_taken_paid_for_and_counted_and_v2_crashes_where_v3_does_not():
    placements = [(0, 30.0, 18.0), (-1, 2.0, 25.0)]  # a slow car ahead, the left lane blocked alongside
    v3, _, _ = _road_with(placements, HighwayStyleEnvV3, HighwayStyleConfigV3(vehicles_count=2, shield_cost=0.25))
    v2, _, _ = _road_with(placements, HighwayStyleEnvV2)
    crashed_v2 = any(v2.step(FASTER)[2] for _ in range(40))
    overrides, terms, taken = 0, [], []
    for _ in range(40):
        _, _, terminated, _, info = v3.step(FASTER)
        overrides += info["shielded"]
        terms.append(info["reward_terms"]["shield"])
        taken.append(info["action_taken"])
        assert info["shield_overrides"] == overrides
        assert not terminated, "the shield should have braked in time"
    assert crashed_v2, "pressing FASTER behind a slow car crashes without the shield"
    assert overrides > 0 and v3.shield_overrides == overrides
    assert sorted(set(terms)) == ([-0.25, 0.0] if overrides < 40 else [-0.25])
    assert all(t == -0.25 for t, a in zip(terms, taken) if a != FASTER)
    assert v3.episode_metrics().shield_share == pytest.approx(overrides / 40)
    assert v3.episode_metrics(since=20).shield_share == pytest.approx(sum(t < 0 for t in terms[20:]) / 20)
    assert v2.episode_metrics().shield_share == 0.0
    v2.close(), v3.close()


def test_the_last_steps_info_carries_the_shield_share():
    env = HighwayStyleEnvV3(HighwayStyleConfigV3(duration_s=2.0))
    env.reset(seed=1)
    for _ in range(20):
        *_, terminated, truncated, info = env.step(LANE_RIGHT)
        if terminated or truncated:
            break
    assert truncated and "episode_metrics" in info
    assert info["episode_metrics"]["shield_share"] == pytest.approx(info["shield_overrides"] / 20)
    env.close()


def test_the_scenario_offers_v3_with_the_shield_term():
    assert 3 in get_scenario("highway").versions
    adapter = make_adapter("highway", 3)
    try:
        assert adapter.term_names[-1] == "shield"
    finally:
        adapter.close()
    with pytest.raises(ValueError, match="must be 0 or more"):
        HighwayStyleEnvV3(HighwayStyleConfigV3(shield_cost=-1.0))
