"""Randomised starts of the single- and two-player scenarios (paper appendix A.1)."""

from __future__ import annotations

import numpy as np
import pytest

from envs.football import grf_single_player_v0, grf_two_player_v0, pitch
from envs.football.scenarios import (BALL_X, BALL_Y, FIELD_X, FIELD_Y, NEAR_BALL, SINGLE_PLAYER, TWO_PLAYER,
                                     random_layout)


@pytest.mark.parametrize("scenario", [SINGLE_PLAYER, TWO_PLAYER], ids=lambda s: s.name)
def test_random_layouts_obey_the_rules_over_many_seeds(scenario):
    balls = []
    for seed in range(300):
        layout = random_layout(scenario, np.random.default_rng(seed))
        ball = np.array(layout.ball)
        balls.append(ball)
        assert BALL_X[0] <= ball[0] <= BALL_X[1] and BALL_Y[0] <= ball[1] <= BALL_Y[1]
        assert len(layout.left) == len(layout.right) == scenario.players_per_team
        first = np.array(layout.left[1][:2])
        assert NEAR_BALL[0] - 1e-9 <= np.linalg.norm(first - ball) <= NEAR_BALL[1] + 1e-9
        # Goalkeepers inside their own boxes (the right keeper defends x = +1).
        assert pitch.in_penalty_area(-layout.left[0][0], -layout.left[0][1])
        assert pitch.in_penalty_area(layout.right[0][0], layout.right[0][1])
        for x, y, _ in layout.left[2:] + layout.right[1:]:
            assert FIELD_X[0] <= x <= FIELD_X[1] and FIELD_Y[0] <= y <= FIELD_Y[1]
    # The ball really is spread over the pitch, not parked in one place.
    balls = np.array(balls)
    assert balls[:, 0].min() < -0.6 and balls[:, 0].max() > 0.6
    assert balls[:, 1].min() < -0.25 and balls[:, 1].max() > 0.25
    same = random_layout(scenario, np.random.default_rng(7)) == random_layout(scenario, np.random.default_rng(7))
    assert same


@pytest.mark.parametrize("module", [grf_single_player_v0, grf_two_player_v0], ids=lambda m: m.__name__)
def test_engine_starts_where_the_layout_says(module):
    env = module.parallel_env()
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        layout = env._plan.layout
        view = env._views[0]
        expected_own = np.array([p[:2] for p in layout.left])
        expected_opp = np.array([p[:2] for p in layout.right])
        # gfootball scales formation positions by about 1%.
        assert np.allclose(view.own_pos, expected_own, atol=0.015)
        assert np.allclose(view.opp_pos, expected_opp, atol=0.015)
        assert np.allclose(view.ball[:2], layout.ball, atol=0.01)
        # The first controlled player is the one next to the ball.
        assert view.controlled[0] == 1
    first = env.reset(seed=3)[0]
    again = env.reset(seed=3)[0]
    agent = env.possible_agents[0]
    assert np.array_equal(first[agent]["observation"], again[agent]["observation"])
    env.close()


def test_small_scenarios_end_within_400_steps_with_only_our_agents():
    env = grf_single_player_v0.parallel_env()
    assert env.possible_agents == ["team_0_player_0"]
    env.reset(seed=0)
    steps = 0
    while env.agents:
        env.step({"team_0_player_0": 0})
        steps += 1
    assert steps <= 400
    with pytest.raises(ValueError, match="built-in AI"):
        grf_two_player_v0.parallel_env(opponent="agents")
    env.close()
