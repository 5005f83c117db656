"""The football envs with episode memory (grf_single_player_v4, grf_two_player_v3, grf_5v5_v2): v1's features,
then the team's episode so far, which the scripted teachers pace themselves by."""

from __future__ import annotations

import numpy as np
import pytest

from envs.football.features import MEMORY, FeatureEncoder, FeatureLayout
from envs.football.metrics import TeamStats, memory_values
from envs.football.team_view import OWNER_OWN

PAIRS = [("grf_single_player_v4", "grf_single_player_v1", "grf-single-player", {}),
         ("grf_two_player_v3", "grf_two_player_v1", "grf-two-player", {}),
         ("grf_5v5_v2", "grf_5v5_v1", "grf-5v5", {"opponent": "builtin_ai"})]


def _module(name):
    import importlib

    return importlib.import_module(f"envs.football.{name}")


@pytest.mark.parametrize("new, old, scenario, kwargs", PAIRS, ids=[p[0] for p in PAIRS])
def test_the_features_are_v1s_then_the_teams_episode_so_far(new, old, scenario, kwargs):
    from marl.imitation import load_teacher

    with_memory, without = _module(new).parallel_env(**kwargs), _module(old).parallel_env(**kwargs)
    obs, _ = with_memory.reset(seed=4)
    obs_old, _ = without.reset(seed=4)
    teacher = load_teacher(scenario, {})  # it keeps the ball for spells, as the memory is for
    teacher.reset()

    def counted(on_ball):  # the spell on the ball, from the view after the step (or the reset)
        view = with_memory.team_view("team_0")
        return on_ball + 1 if view.owner == OWNER_OWN and view.owner_player in view.controlled.tolist() else 0

    on_ball = longest = counted(0)
    for _ in range(120):
        for agent in obs:
            features = obs[agent]["observation"]
            assert features.shape == (obs_old[agent]["observation"].shape[0] + len(MEMORY),)
            assert np.array_equal(features[:-len(MEMORY)], obs_old[agent]["observation"])  # v1's, unchanged
            expected = memory_values(with_memory.team_stats("team_0"), on_ball)
            assert features[-len(MEMORY):] == pytest.approx(expected, abs=1e-6)
        actions = dict(zip(with_memory.agents, np.atleast_1d(teacher.act(with_memory)).tolist()))
        obs, _, terminations, _, _ = with_memory.step(actions)
        obs_old, *_ = without.step(actions)
        on_ball = counted(on_ball)
        longest = max(longest, on_ball)
        if any(terminations.values()):
            break
    assert longest >= 3  # a spell on the ball was counted
    assert with_memory.observation_space(with_memory.possible_agents[0])["observation"].shape == (
        without.observation_space(without.possible_agents[0])["observation"].shape[0] + len(MEMORY),)


def test_the_memory_by_hand():
    stats = TeamStats(steps=4, hold_steps=1, moves={"run": 1, "dribble": 0, "sprint": 3}, sum_x=2.0, sum_y=-0.84)
    values = dict(zip(MEMORY, memory_values(stats, on_ball=30)))
    assert values["mean_x"] == pytest.approx(0.5)
    assert values["mean_y"] == pytest.approx(-0.5)  # y scaled by 1 / 0.42, as positions are
    assert values["hold_share"] == pytest.approx(0.25)
    assert (values["run_share"], values["dribble_share"], values["sprint_share"]) == pytest.approx((0.25, 0.0, 0.75))
    assert values["on_ball"] == pytest.approx(30 / 200)
    assert values["on_ball_fine"] == 1.0  # the fine scale saturates at 20 steps
    assert memory_values(TeamStats(), 0) == [0.0] * len(MEMORY)


def test_the_encoder_asks_for_the_memory_exactly_when_its_layout_has_it():
    import envs.football.grf_two_player_v1 as v1

    env = v1.parallel_env()
    env.reset(seed=0)
    view = env.team_view("team_0")
    plain, remembering = FeatureEncoder(FeatureLayout(3, 3), 400), FeatureEncoder(FeatureLayout(3, 3, memory=True), 400)
    with pytest.raises(ValueError, match="has an episode_memory group: give the team's memory_values"):
        remembering.encode(view)
    with pytest.raises(ValueError, match="has no episode_memory group"):
        plain.encode(view, [0.0] * len(MEMORY))
    features, _ = remembering.encode(view, [0.5] * len(MEMORY))
    assert np.array_equal(features[:, :-len(MEMORY)], plain.encode(view)[0])
    assert np.all(features[:, -len(MEMORY):] == 0.5)


@pytest.mark.parametrize("env_id, module, scenario, version", [
    ("lcmsp/GRFSinglePlayer-v4", "grf_single_player_v4", "grf-single-player", 4),
    ("lcmsp/GRFTwoPlayer-v3", "grf_two_player_v3", "grf-two-player", 3),
    ("lcmsp/GRF5v5-v2", "grf_5v5_v2", "grf-5v5", 2),
])
def test_the_memory_versions_are_registered_and_pass_the_parallel_api_test(env_id, module, scenario, version):
    import gymnasium
    from pettingzoo.test import parallel_api_test

    from envs import register_envs
    from envs.scenarios import get_scenario

    register_envs()
    env = gymnasium.make(env_id)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape[-1] == env.observation_space["observation"].shape[-1]
    env.close()
    assert version in get_scenario(scenario).versions
    parallel_api_test(_module(module).parallel_env(), num_cycles=20)
