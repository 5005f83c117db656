"""grf_single_player_v3: v2 with the approach to the asked shot zone shaped ten times as strongly."""

from __future__ import annotations

import pytest

from envs.football import pitch
from envs.football.events import StepEvents
from envs.football.rewards import RewardModel
from envs.football.rewards_v2 import TERMS_SINGLE_PLAYER_V2
from envs.football.rewards_v3 import TERMS_SINGLE_PLAYER_V3
from envs.styles import GRF_SINGLE_PLAYER

V2 = RewardModel(TERMS_SINGLE_PLAYER_V2, GRF_SINGLE_PLAYER)
V3 = RewardModel(TERMS_SINGLE_PLAYER_V3, GRF_SINGLE_PLAYER)
STEPS = [
    StepEvents(mean_x=0.4, prev_mean_x=0.3, carrier_move="run", steps_left=300),
    StepEvents(mean_x=0.75, prev_mean_x=0.7, shot_zone="penalty_area", first_zone_shot=True, steps_left=200),
    StepEvents(goals_for=1, goal_shot_zone="penalty_area", steps_left=199, match_over=True),
]


def _paid(model: RewardModel, style: dict, events: StepEvents) -> dict[str, float]:
    weights = model.weights(GRF_SINGLE_PLAYER.to_vector(style, fill_neutral=True))[0]
    return dict(zip(model.names, (weights * model.values(events)).tolist()))


@pytest.mark.parametrize("events", STEPS)
def test_v3_pays_ten_times_v2s_approach_and_v2s_every_other_term(events):
    style = {"shot_penalty_area": 1.0, "move_run": 1.0, "area_x_front": 1.0}
    v2, v3 = _paid(V2, style, events), _paid(V3, style, events)
    assert list(v3) == list(v2)  # the same names in the same order: a v3 run can start from v2 weights
    for name in v2:
        assert v3[name] == pytest.approx(v2[name] * (10.0 if name.startswith("approach_") else 1.0), abs=1e-9), name


def test_the_approach_term_by_hand():
    step = StepEvents(mean_x=0.4, prev_mean_x=0.3)
    start = pitch.PENALTY_AREA_X  # 0.686: the distance to the zone is start - x, over the pitch's length 2
    expected = 10.0 * (0.995 * -(start - 0.4) / 2 + (start - 0.3) / 2)
    assert _paid(V3, {"shot_penalty_area": 1}, step)["approach_penalty_area"] == pytest.approx(expected, abs=1e-6)
    assert _paid(V3, {"shot_goal_area": 1}, step)["approach_penalty_area"] == 0.0


def test_v3_env_passes_the_parallel_api_test_and_is_registered():
    import gymnasium
    from pettingzoo.test import parallel_api_test

    from envs import register_envs
    from envs.football import grf_single_player_v3
    from envs.scenarios import get_scenario

    env = grf_single_player_v3.parallel_env()
    parallel_api_test(env, num_cycles=30)
    env.reset(seed=3, options={"style": {"shot_penalty_area": 1.0}})
    approach = 0.0
    for _ in range(20):
        _, _, _, _, infos = env.step({agent: 5 for agent in env.agents})  # run right, toward the zone
        approach += next(iter(infos.values()))["reward_terms"]["approach_penalty_area"]
    assert approach > 0.0
    env.close()
    assert get_scenario("grf-single-player").check_version(3) == 3
    register_envs()
    single = gymnasium.make("lcmsp/GRFSinglePlayer-v3")
    single.reset(seed=0)
    single.close()
