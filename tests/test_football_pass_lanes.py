"""grf_5v5_v3: v1's features, then each teammate's pass lane, open exactly where the 5v5 teacher may pass."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from envs.football.features import LANE_GAP_CAP, PASS_LANE_VALUES, FeatureEncoder, FeatureLayout
from envs.football.teacher import SquadSettings, _lane_clear


def _flags_match_the_rule(with_lanes, without, obs, obs_old, teacher, pass_range, clearance, steps=150):
    """Steps both envs with ``teacher``'s actions; at every step each agent's features are ``without``'s, then
    lanes whose open flags are ``pass_range`` and ``_lane_clear(clearance)``. The flag values seen."""
    width = PASS_LANE_VALUES * (with_lanes.layout.n_own - 1)
    seen = set()
    for _ in range(steps):
        if not with_lanes.agents:
            break
        view = with_lanes.team_view("team_0")
        for i, agent in enumerate(with_lanes.agents):
            features = obs[agent]["observation"]
            assert np.array_equal(features[:-width], obs_old[agent]["observation"])  # the version before, unchanged
            me = int(view.controlled[i])
            x, y = map(float, view.own_pos[me])
            for slot, j in enumerate(j for j in range(len(view.own_pos)) if j != me):
                mx, my = map(float, view.own_pos[j])
                expected = (pass_range[0] <= math.hypot(mx - x, my - y) <= pass_range[1]
                            and _lane_clear(view, x, y, mx, my, clearance))
                assert features[-width + PASS_LANE_VALUES * slot + 1] == float(expected)
                seen.add(expected)
        actions = dict(zip(with_lanes.agents, np.atleast_1d(teacher.act(with_lanes)).tolist()))
        obs, *_ = with_lanes.step(actions)
        obs_old, *_ = without.step(actions)
    return seen


def _view(own, opp, controlled):
    return SimpleNamespace(own_pos=np.array(own, dtype=np.float32), opp_pos=np.array(opp, dtype=np.float32),
                           controlled=np.array(controlled))


def test_the_lanes_by_hand():
    encoder = FeatureEncoder(FeatureLayout(3, 3, pass_lanes=True), 3000)
    # The agent (slot 1) at the centre spot; the keeper far behind, a teammate 0.2 ahead.
    own = [(-0.9, 0.0), (0.0, 0.0), (0.2, 0.0)]
    lanes = encoder.pass_lanes(_view(own, [(0.1, 0.03), (-0.05, 0.0), (0.5, 0.0)], [1]))
    (keeper_gap, keeper_open, mate_gap, mate_open), = lanes.tolist()
    # Toward the mate, the opponent 0.03 off the line closes it; the one behind the agent and the one past the
    # mate do not count.
    assert mate_gap == pytest.approx(0.03 / LANE_GAP_CAP, abs=1e-6)
    assert mate_open == 0.0
    assert keeper_gap == 0.0  # (-0.05, 0) stands on the keeper's line
    assert keeper_open == 0.0
    lanes = encoder.pass_lanes(_view(own, [(0.1, 0.06), (0.5, 0.3), (0.6, -0.2)], [1]))
    assert lanes[0, 2:].tolist() == pytest.approx([0.06 / LANE_GAP_CAP, 1.0])  # clear by more than 0.04: open
    assert lanes[0, 0] == 1.0  # nobody beside the keeper's line: the capped gap


def test_a_teammate_too_near_or_too_far_is_not_open():
    encoder = FeatureEncoder(FeatureLayout(3, 3, pass_lanes=True), 3000)
    empty = [(0.9, 0.4), (0.9, -0.4), (0.95, 0.0)]
    near = encoder.pass_lanes(_view([(-0.9, 0.0), (0.0, 0.0), (0.05, 0.0)], empty, [1, 2]))
    assert near[:, 3].tolist() == [0.0, 0.0]  # 0.05 apart, under the 0.08 of the range, both ways
    far = encoder.pass_lanes(_view([(-0.9, 0.0), (0.0, 0.0), (0.0, 0.42)], empty, [1]))
    assert far[0, 3] == 1.0  # 0.42: in range
    farther = encoder.pass_lanes(_view([(-0.9, 0.0), (0.0, -0.1), (0.0, 0.42)], empty, [1]))
    assert farther[0, 3] == 0.0  # 0.52: out of it


def test_the_features_are_v1s_then_lanes_the_teacher_agrees_are_open():
    import envs.football.grf_5v5_v1 as v1
    import envs.football.grf_5v5_v3 as v3
    from marl.imitation import load_teacher

    with_lanes, without = v3.parallel_env(opponent="builtin_ai"), v1.parallel_env(opponent="builtin_ai")
    obs, _ = with_lanes.reset(seed=3)
    obs_old, _ = without.reset(seed=3)
    teacher = load_teacher("grf-5v5", {})
    teacher.reset()
    squad = SquadSettings()
    width = PASS_LANE_VALUES * (with_lanes.layout.n_own - 1)
    seen = _flags_match_the_rule(with_lanes, without, obs, obs_old, teacher, squad.pass_range, squad.lane_clearance)
    assert seen == {True, False}
    assert with_lanes.observation_space(with_lanes.possible_agents[0])["observation"].shape == (
        without.observation_space(without.possible_agents[0])["observation"].shape[0] + width,)


def test_v3_is_registered_and_passes_the_parallel_api_test():
    import gymnasium
    from pettingzoo.test import parallel_api_test

    import envs.football.grf_5v5_v3 as v3
    from envs import register_envs
    from envs.scenarios import get_scenario

    register_envs()
    env = gymnasium.make("lcmsp/GRF5v5-v3")
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape[-1] == env.observation_space["observation"].shape[-1]
    env.close()
    assert 3 in get_scenario("grf-5v5").versions
    parallel_api_test(v3.parallel_env(), num_cycles=20)


def test_two_player_v4_is_v3_then_lanes_open_by_the_two_player_teachers_margins():
    import envs.football.grf_two_player_v3 as v3
    import envs.football.grf_two_player_v4 as v4
    from envs.football.teacher import TeamSettings
    from envs.scenarios import get_scenario
    from marl.imitation import load_teacher

    team = TeamSettings()
    assert (v4.SCENARIO.pass_range, v4.SCENARIO.lane_clearance) == (team.pass_range, team.lane_clearance)
    assert 4 in get_scenario("grf-two-player").versions
    with_lanes, without = v4.parallel_env(), v3.parallel_env()
    style = {"styles": {agent: with_lanes.spec.to_vector({"pass": 1.0}, fill_neutral=True)
                        for agent in with_lanes.possible_agents}}
    obs, _ = with_lanes.reset(seed=5, options=style)
    obs_old, _ = without.reset(seed=5, options=style)
    teacher = load_teacher("grf-two-player", {})
    teacher.reset()
    seen = _flags_match_the_rule(with_lanes, without, obs, obs_old, teacher, team.pass_range, team.lane_clearance)
    assert seen == {True, False}
