"""grf_single_player_v2 and grf_two_player_v2: a shot from the penalty area costs no style term."""

from __future__ import annotations

import pytest

from envs.football import pitch
from envs.football.events import EventDetector, StepEvents
from envs.football.features import FeatureEncoder, FeatureLayout
from envs.football.rewards import RewardModel
from envs.football.rewards_v1 import TERMS_SINGLE_PLAYER_V1, TERMS_TWO_PLAYER_V1
from envs.football.rewards_v2 import TERMS_SINGLE_PLAYER_V2, TERMS_TWO_PLAYER_V2, zone_distance
from envs.football.team_view import team_view
from envs.styles import GRF_SINGLE_PLAYER, GRF_TWO_PLAYER
from tests.football_raw import raw_observation

SINGLE_V1 = RewardModel(TERMS_SINGLE_PLAYER_V1, GRF_SINGLE_PLAYER)
SINGLE = RewardModel(TERMS_SINGLE_PLAYER_V2, GRF_SINGLE_PLAYER)
TWO = RewardModel(TERMS_TWO_PLAYER_V2, GRF_TWO_PLAYER)
STYLE = {"shot_penalty_area": 1.0, "move_run": 1.0}


def term(model: RewardModel, spec, style: dict, events: StepEvents, name: str) -> float:
    weights = model.weights(spec.to_vector(style, fill_neutral=True))[0]
    return float((weights * model.values(events))[model.names.index(name)])


def _events(raws):
    encoder = FeatureEncoder(FeatureLayout(2, 2), 400)
    detector = EventDetector(encoder.spacing)
    return [detector.step([team_view(raw, 0), team_view(raw, 1)], match_over=False)[0] for raw in raws]


RUNNING = [[1, 0, 0, 0, 0, 0, 0, 0, 0, 0]]  # player 1 holds a direction: a run


def _shot_saved_then_won_back(shooter_x: float) -> list[StepEvents]:
    """Our player runs with the ball, shoots from x = shooter_x, the keeper holds it, our player wins it back."""
    left, right = [(-1.0, 0.0), (shooter_x, 0.0)], [(1.0, 0.0), (0.3, 0.2)]
    return _events([
        raw_observation(left, right, ball=(shooter_x, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=RUNNING),
        raw_observation(left, right, ball=(shooter_x + 0.04, 0.0, 0.1), ball_direction=(0.05, 0.0, 0.0)),
        raw_observation(left, right, ball=(0.99, 0.0, 0.1), owned_team=1, owned_player=0),  # the keeper's save
        raw_observation(left, right, ball=(0.9, 0.0, 0.1), owned_team=1, owned_player=0),
        raw_observation(left, right, ball=(shooter_x, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=RUNNING),
        raw_observation(left, right, ball=(0.3, 0.2, 0.1), owned_team=1, owned_player=1),  # a plain loss
    ])


def test_a_shot_from_the_penalty_area_costs_neither_possession_nor_the_move_term():
    carry, shot, saved, held, regained, lost = _shot_saved_then_won_back(0.8)
    assert shot.shot_zone == "penalty_area"
    assert saved.possession_lost and saved.possession_lost_to_shot
    # v1 charged the save as a lost possession and stopped paying the run once the keeper had the ball.
    assert term(SINGLE_V1, GRF_SINGLE_PLAYER, STYLE, saved, "get_possession") == pytest.approx(-0.1)
    assert term(SINGLE_V1, GRF_SINGLE_PLAYER, STYLE, held, "move_run") == 0.0
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, saved, "get_possession") == 0.0
    assert [term(SINGLE, GRF_SINGLE_PLAYER, STYLE, e, "move_run") for e in (carry, shot, saved, held)] == \
        pytest.approx([0.01] * 4)
    assert held.shot_move == "run"
    # Winning the ball back after the shot pays nothing either, and it ends the shot's credit.
    assert regained.possession_won and regained.possession_won_after_shot
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, regained, "get_possession") == 0.0
    assert regained.shot_move is None
    # A plain loss afterwards costs as in v1.
    assert lost.possession_lost and not lost.possession_lost_to_shot and lost.shot_move is None
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, lost, "get_possession") == pytest.approx(-0.1)
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, lost, "move_run") == 0.0


def test_a_shot_from_outside_the_penalty_area_keeps_possession_neutral_but_stops_the_move_term():
    _, shot, saved, held, *_ = _shot_saved_then_won_back(0.3)
    assert shot.shot_zone == "outside"
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, saved, "get_possession") == 0.0
    assert held.shot_move is None
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, held, "move_run") == 0.0


def test_a_loss_after_the_shooter_gathered_the_rebound_costs_as_any_loss():
    left, right = [(-1.0, 0.0), (0.8, 0.0)], [(1.0, 0.0), (0.3, 0.2)]
    events = _events([
        raw_observation(left, right, ball=(0.8, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=RUNNING),
        raw_observation(left, right, ball=(0.84, 0.0, 0.1), ball_direction=(0.05, 0.0, 0.0)),  # the shot
        raw_observation(left, right, ball=(0.9, 0.0, 0.1), owned_team=0, owned_player=1),  # the rebound, ours
        raw_observation(left, right, ball=(0.9, 0.0, 0.1), owned_team=1, owned_player=1),  # tackled
    ])
    assert events[1].shot_zone == "penalty_area"
    lost = events[-1]
    assert lost.possession_lost and not lost.possession_lost_to_shot
    assert term(SINGLE, GRF_SINGLE_PLAYER, STYLE, lost, "get_possession") == pytest.approx(-0.1)
    assert lost.shot_move is None


@pytest.mark.parametrize("x, y, zone, expected", [
    (0.8, 0.0, "penalty_area", 0.0), (0.686, 0.249, "penalty_area", 0.0), (0.5, 0.0, "penalty_area", 0.186),
    (0.686, 0.349, "penalty_area", 0.1), (0.8, 0.0, "goal_area", 0.095), (0.895, -0.213, "goal_area", 0.1),
])
def test_zone_distance_is_the_distance_to_the_zone_rectangle(x, y, zone, expected):
    assert zone_distance(x, y, zone) == pytest.approx(expected, abs=1e-3)


def test_the_approach_term_is_the_discounted_potential_difference_weighted_by_the_shot_style():
    step = StepEvents(mean_x=0.4, prev_mean_x=0.3)
    start = pitch.PENALTY_AREA_X  # 0.686
    expected = 0.995 * -(start - 0.4) / 2 + (start - 0.3) / 2
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_penalty_area": 1}, step, "approach_penalty_area") == \
        pytest.approx(expected, abs=1e-6)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_goal_area": 1}, step, "approach_penalty_area") == 0.0
    assert term(TWO, GRF_TWO_PLAYER, {"shot_penalty_area": 1}, step, "approach_penalty_area") == \
        pytest.approx(expected, abs=1e-6)
    inside = StepEvents(mean_x=0.9, prev_mean_x=0.8)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_penalty_area": 1}, inside, "approach_penalty_area") == 0.0
    # The potential is 0 once the episode ends, so the terms of an episode sum to about -Φ(start).
    ended = StepEvents(mean_x=0.4, prev_mean_x=0.3, match_over=True)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_penalty_area": 1}, ended, "approach_penalty_area") == \
        pytest.approx((start - 0.3) / 2, abs=1e-6)


def test_the_goal_bonus_is_a_term_of_its_own_and_pays_what_v1s_shot_term_paid():
    goal = StepEvents(goals_for=1, goal_shot_zone="penalty_area", steps_left=300, match_over=True)
    style = {"shot_penalty_area": 1}
    # v1 paid 0.03 x 300 + 1 = 10 in its shot term; v2 pays it in scored_penalty_area.
    assert term(SINGLE_V1, GRF_SINGLE_PLAYER, style, goal, "shot_penalty_area") == pytest.approx(10.0)
    assert term(SINGLE, GRF_SINGLE_PLAYER, style, goal, "scored_penalty_area") == pytest.approx(10.0)
    assert term(SINGLE, GRF_SINGLE_PLAYER, style, goal, "shot_penalty_area") == 0.0
    # A goal from elsewhere keeps the rest of the episode's style reward (0.03 x 300), without the margin.
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_goal_area": 1}, goal, "scored_goal_area") == pytest.approx(9.0)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {}, goal, "scored_penalty_area") == 0.0
    assert term(TWO, GRF_TWO_PLAYER, style, goal, "scored_penalty_area") == pytest.approx(10.0)
    shot = StepEvents(shot_zone="penalty_area", steps_left=300)
    assert term(SINGLE, GRF_SINGLE_PLAYER, style, shot, "shot_penalty_area") == pytest.approx(0.2)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {}, shot, "shot_penalty_area") == 0.0


def test_the_first_shot_from_the_asked_zone_pays_the_rest_of_the_episodes_style_reward():
    first = StepEvents(shot_zone="penalty_area", first_zone_shot=True, steps_left=300)
    # 0.2 for the shot and R x 300 = 0.03 x 300 = 9, what holding three styles for the rest could pay.
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_penalty_area": 1}, first, "shot_penalty_area") == pytest.approx(9.2)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_goal_area": 1}, first, "shot_goal_area") == 0.0
    # Scoring from it still beats missing it: the goal adds R x steps left + 1 and ends the episode.
    goal = StepEvents(goals_for=1, goal_shot_zone="penalty_area", steps_left=298, match_over=True)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_penalty_area": 1}, goal, "scored_penalty_area") > 0.03 * 298


def test_only_the_first_shot_from_each_zone_is_flagged():
    left, right = [(-1.0, 0.0), (0.8, 0.0)], [(1.0, 0.0), (0.3, 0.2)]
    carry = raw_observation(left, right, ball=(0.8, 0.0, 0.1), owned_team=0, owned_player=1)
    kick = raw_observation(left, right, ball=(0.84, 0.0, 0.1), ball_direction=(0.05, 0.0, 0.0))
    far = [(-1.0, 0.0), (0.95, 0.0)]
    carry_close = raw_observation(far, right, ball=(0.95, 0.0, 0.1), owned_team=0, owned_player=1)
    kick_close = raw_observation(far, right, ball=(0.97, 0.0, 0.1), ball_direction=(0.05, 0.0, 0.0))
    events = _events([carry, kick, carry, kick, carry_close, kick_close])
    shots = [(e.shot_zone, e.first_zone_shot) for e in events if e.shot_zone]
    assert shots == [("penalty_area", True), ("penalty_area", False), ("goal_area", True)]


def test_v2_keeps_every_v1_term_and_adds_the_approach_and_scored_terms():
    for v1, v2 in ((TERMS_SINGLE_PLAYER_V1, TERMS_SINGLE_PLAYER_V2), (TERMS_TWO_PLAYER_V1, TERMS_TWO_PLAYER_V2)):
        names_v1, names_v2 = [t.name for t in v1], [t.name for t in v2]
        assert set(names_v2) - set(names_v1) == {"approach_goal_area", "approach_penalty_area", "scored_goal_area",
                                                 "scored_penalty_area"}
        assert set(names_v1) <= set(names_v2)
    # Without a shot, v2 pays what v1 pays.
    plain = StepEvents(possession_won=True, carrier_move="run", mean_x=0.1, prev_mean_x=0.0)
    for name in ("get_possession", "move_run", "area_x_middle", "shaping_x_front"):
        style = {"move_run": 1, "area_x_middle": 1, "area_x_front": 1}
        assert term(SINGLE, GRF_SINGLE_PLAYER, style, plain, name) == term(SINGLE_V1, GRF_SINGLE_PLAYER, style, plain, name)


@pytest.mark.parametrize("module_name", ["grf_single_player_v2", "grf_two_player_v2"])
def test_v2_envs_pass_the_parallel_api_test_and_name_every_term(module_name):
    import importlib

    from pettingzoo.test import parallel_api_test

    module = importlib.import_module(f"envs.football.{module_name}")
    env = module.parallel_env()
    parallel_api_test(env, num_cycles=30)
    env.reset(seed=3, options={"style": {"shot_penalty_area": 1.0}})
    paid = {}
    for _ in range(20):
        _, _, _, _, infos = env.step({agent: 5 for agent in env.agents})  # everybody runs right, toward the zone
        for name, value in next(iter(infos.values()))["reward_terms"].items():
            paid[name] = paid.get(name, 0.0) + value
    assert set(paid) == {t.name for t in module.SCENARIO.reward_terms}
    assert paid["approach_penalty_area"] > 0.0 and paid["approach_goal_area"] == 0.0
    env.close()

