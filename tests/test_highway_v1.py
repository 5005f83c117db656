"""lcmsp/HighwayStyle-v1: its reward terms by hand, its time features, and scripted drives on the real simulator."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401
from envs.highway.rewards_v1 import RewardCoefficientsV1, lane_potential, reward_terms_v1
from envs.styles import HIGHWAY

LANE_LEFT, IDLE, LANE_RIGHT = 0, 1, 2


def _terms(style=None, **overrides):
    style = HIGHWAY.coerce(style or {})
    args = dict(speed_mps=25.0, ttc_s=10.0, lane_group_name="middle", lane_change_completed=False, since_change_s=40.0,
                crashed=False, steps_left=300, potential_before=0.0, potential_after=0.0,
                coefficients=RewardCoefficientsV1(), speed_range_mps=(20.0, 30.0), ttc_horizon_s=10.0, episode_s=40.0)
    return reward_terms_v1(style, **{**args, **overrides})


@pytest.mark.parametrize("omega, since_s, expected", [
    (1.0, 2.6, 0.5),    # T(1) = 2.5 s: paid
    (1.0, 2.0, -0.5),   # too soon
    (0.5, 10.0, 0.5),   # T(0.5) = 10 s
    (0.5, 9.9, -0.5),
    (0.2, 40.0, -0.5),  # T(0.2) = 62.5 s is longer than an episode: never paid
    (0.0, 40.0, -0.5),
])
def test_change_lane_pays_a_completed_change_only_after_its_interval(omega, since_s, expected):
    terms = _terms({"change_lane": omega}, lane_change_completed=True, since_change_s=since_s)
    assert terms["change_lane"] == pytest.approx(expected)
    assert _terms({"change_lane": omega}, since_change_s=since_s)["change_lane"] == 0.0


def test_a_crash_costs_the_best_driving_of_the_rest_of_the_episode_up_to_the_horizon():
    # R = 0.4 + 0.2 + 0.2 = 0.8 a step; H = 100 steps.
    assert _terms(crashed=True, steps_left=300)["collision"] == pytest.approx(-80.0)
    assert _terms(crashed=True, steps_left=30)["collision"] == pytest.approx(-24.0)
    assert _terms(steps_left=30)["collision"] == 0.0


def test_lane_potential_is_zero_in_the_asked_lanes_and_falls_with_the_distance():
    left = HIGHWAY.coerce({"lane_left": 1})
    assert lane_potential(left, 0.0, 4, 1.0) == 0.0
    assert lane_potential(left, 1.5, 4, 1.0) == pytest.approx(-0.5)
    assert lane_potential(left, 3.0, 4, 1.0) == pytest.approx(-1.0)
    middle = HIGHWAY.coerce({"lane_middle": 1})
    assert lane_potential(middle, 0.0, 4, 1.0) == pytest.approx(-1 / 3)
    assert lane_potential(middle, 1.7, 4, 1.0) == 0.0
    assert lane_potential(HIGHWAY.coerce({}), 3.0, 4, 1.0) == 0.0
    shaped = _terms(potential_before=-1.0, potential_after=-0.5)["lane_shaping"]
    assert shaped == pytest.approx(0.99 * -0.5 + 1.0)


def test_registered_v1_passes_check_env_and_adds_two_time_features():
    env = gym.make("lcmsp/HighwayStyle-v1")
    with pytest.warns(UserWarning):  # the raw heading feature is unbounded, which check_env flags
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0, options={"style": {"speed": 1.0}})
    assert obs.shape == (8 * 8 + 2 + 6,)
    assert obs[64:66].tolist() == [1.0, 1.0]  # the whole episode left, no lane change yet
    assert obs[-6:].tolist() == HIGHWAY.coerce({"speed": 1.0}).tolist()
    obs, *_ = env.step(IDLE)
    assert obs[64] == pytest.approx(399 / 400)
    v0 = gym.make("lcmsp/HighwayStyle-v0")
    assert v0.observation_space.shape == (70,)
    assert set(v0.reset(seed=0)[1]) >= {"lane_change_completed"}


def _drive(style, actions, seed=0, **config):
    env = gym.make("lcmsp/HighwayStyle-v1", **config).unwrapped
    env.reset(seed=seed, options={"style": style})
    infos, observations = [], []
    for action in actions:
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        observations.append(obs)
        if terminated or truncated:
            break
    return env, infos, observations


def test_a_real_lane_change_is_paid_once_and_commands_into_the_road_edge_are_not():
    # Seed 0 starts the ego in the rightmost lane (3).
    env, infos, observations = _drive({"change_lane": 1.0}, [LANE_LEFT] + [IDLE] * 29)
    completed = [i for i, info in enumerate(infos) if info["lane_change_completed"]]
    assert len(completed) == 1 and infos[completed[0]]["lane"] == 2
    assert [info["reward_terms"]["change_lane"] for info in infos].count(0.5) == 1
    assert observations[completed[0]][65] == 0.0  # the time since the last change restarts
    summary = env.episode_metrics()
    assert summary.lane_changes_per_min == pytest.approx(60.0 / 3.0)  # one change in 3 s
    env, infos, _ = _drive({"change_lane": 1.0}, [LANE_RIGHT] * 30)
    assert all(info["lane"] == 3 for info in infos)
    assert all(info["reward_terms"]["change_lane"] == 0.0 for info in infos)
    assert env.episode_metrics().lane_change_action_ratio == 1.0
    assert env.episode_metrics().lane_changes_per_min == 0.0


def test_lane_shaping_telescopes_to_the_potential_difference_over_a_drive():
    # With gamma 1 the shaping terms of a drive sum to Phi(last) - Phi(first); lanes are 4 m apart from y = 0.
    from envs.highway.rewards_v1 import RewardCoefficientsV1

    coefficients = RewardCoefficientsV1(shaping_gamma=1.0)
    env = gym.make("lcmsp/HighwayStyle-v1", rewards=coefficients).unwrapped
    env.reset(seed=0, options={"style": {"lane_left": 1}})
    start_y = float(env.sim.vehicle.position[1])
    total = 0.0
    for action in [LANE_LEFT] * 3 + [IDLE] * 40:
        _, _, terminated, truncated, info = env.step(action)
        total += info["reward_terms"]["lane_shaping"]
        assert not terminated
    end_y = float(env.sim.vehicle.position[1])
    assert end_y < start_y - 4.0  # it moved at least one lane left
    assert total == pytest.approx(-(end_y / 4.0) / 3.0 + (start_y / 4.0) / 3.0, abs=1e-6)
