"""Events that decide rewards, on the real engine: a scripted shot that scores, a 5v5 match played to its end.

The players are driven by a scripted policy on the observation features
(find the ball, sprint at goal, shoot past a given x). The seeds are ones on
which the script scores; if an engine change makes it miss, the test says so
before it judges anything.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from envs.football import grf_single_player_v0
from envs.football.parallel_env import FootballStyleEnv
from envs.football.scenarios import FIVE_V_FIVE
from envs.football.success import meets

BALL = 19  # start of the ball group in every scenario's features (Table 4)
SHOT, SPRINT = 12, 13
# Directions by angle in the team's own frame, every 45 degrees from +x (y grows downwards).
DIRECTIONS = (5, 6, 7, 8, 1, 2, 3, 4)


def _towards(dx: float, dy: float) -> int:
    return DIRECTIONS[round(math.degrees(math.atan2(dy, dx)) / 45.0) % 8]


def striker(observation: dict, shoot_x: float) -> int:
    """Run to the ball; with it, sprint at the goal's centre and shoot once past ``shoot_x``."""
    features, mask = observation["observation"], observation["action_mask"]
    x, y = features[0], features[1] * 0.42
    if features[16] > 0.5:  # on the ball
        if x > shoot_x and mask[SHOT]:
            return SHOT
        if mask[SPRINT]:
            return SPRINT
        return _towards(1.0 - x, -y)
    return _towards(features[BALL + 10] * 2.0, features[BALL + 11] * 0.84)


def _zone_by_hand(x: float, y: float) -> str | None:
    """The laws of the game's boxes in gfootball units: 52.5 m per unit of x, 34 m per 0.42 of y."""
    if x >= 1 - 5.5 / 52.5 and abs(y) <= 9.16 * 0.42 / 34:
        return "goal_area"
    if x >= 1 - 16.5 / 52.5 and abs(y) <= 20.16 * 0.42 / 34:
        return "penalty_area"
    return None


@pytest.fixture(scope="module")
def single():
    env = grf_single_player_v0.parallel_env()
    yield env
    env.close()


@pytest.mark.parametrize("shoot_x,zone", [(0.75, "penalty_area"), (0.85, "goal_area")])
def test_a_scripted_goal_is_credited_to_the_zone_of_its_last_shot(single, shoot_x, zone):
    env = single
    obs, _ = env.reset(seed=3, options={"style": {"shot_goal_area": 1, "shot_penalty_area": 1}})
    raws, totals, steps = [], {}, 0
    while env.agents:
        obs, _, _, _, infos = env.step({agent: striker(o, shoot_x) for agent, o in obs.items()})
        raws.append(env._engine.last_observation)
        for name, value in infos["team_0_player_0"]["reward_terms"].items():
            totals[name] = totals.get(name, 0.0) + value
        steps += 1
    assert list(raws[-1]["score"]) == [1, 0], "the scripted striker no longer scores on seed 3"
    # Where the striker last had the ball before it went in, read off the raw observations.
    last_touch = max(t for t, raw in enumerate(raws) if raw["ball_owned_team"] == 0)
    x, y = raws[last_touch]["left_team"][raws[last_touch]["ball_owned_player"]]
    assert _zone_by_hand(float(x), float(y)) == zone
    stats = env.team_stats("team_0")
    assert stats.goal_shot_zones == [zone]
    other = "goal_area" if zone == "penalty_area" else "penalty_area"
    # One shot from the zone and its goal: 0.2 x (1 + 5); nothing for the other zone.
    assert totals[f"shot_{zone}"] == pytest.approx(0.2 * (1 + 5))
    assert totals[f"shot_{other}"] == 0.0
    assert meets(f"shot_{zone}", stats) and not meets(f"shot_{other}", stats)
    assert steps < 400  # the goal ended the episode


def test_a_5v5_match_played_to_its_end_pays_win_once_with_the_right_sign():
    # The 5v5 scenario, full rules, with its match cut to 300 steps (the scenario is the env's setting).
    scenario = dataclasses.replace(FIVE_V_FIVE, level="lcmsp_5v5_300_steps_test", game_duration=300)
    env = FootballStyleEnv(scenario)
    try:
        sides = set()
        for seed in (1, 3):  # team_0 plays from the left on seed 1, from the right on seed 3
            obs, infos = env.reset(seed=seed, options={"styles": {"team_0": {"win": 1.0}, "team_1": {"win": 0.5}}})
            side = infos["team_0_player_0"]["side"]
            sides.add(side)
            paid = []
            while env.agents:
                # team_0 attacks; team_1 walks off towards a touchline and leaves the way clear.
                actions = {agent: striker(o, 0.8) if agent.startswith("team_0") else 3 for agent, o in obs.items()}
                obs, _, _, _, infos = env.step(actions)
                paid.append([infos[agent]["reward_terms"]["win"] for agent in env.possible_agents])
            paid = np.array(paid)
            metrics = infos["team_0_player_0"]["episode_metrics"]
            assert metrics["team_0"]["score"] > metrics["team_1"]["score"], f"team_0 did not win on seed {seed}"
            assert len(paid) == 300
            assert np.flatnonzero(paid.any(axis=1)).tolist() == [299], side  # paid at the final step only
            assert paid[-1].tolist() == [1.0] * 4 + [-0.5] * 4, side  # +w_win for the winners, -w_win for the losers
            assert metrics["team_0"]["win"] == 1 and metrics["team_1"]["win"] == 0
        assert sides == {"left", "right"}
    finally:
        env.close()
