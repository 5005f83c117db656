"""grf_single_player_v1 and grf_two_player_v1: their reward terms by hand, on crafted events and the real engine."""

from __future__ import annotations

import numpy as np
import pytest

from envs.football.events import EventDetector, StepEvents
from envs.football.features import FeatureEncoder, FeatureLayout
from envs.football.rewards import RewardModel
from envs.football.rewards_v1 import TERMS_5V5_V1, TERMS_SINGLE_PLAYER_V1, TERMS_TWO_PLAYER_V1
from envs.football.rewards_v2 import TERMS_SINGLE_PLAYER_V2
from envs.football.team_view import team_view
from envs.styles import GRF_5V5, GRF_SINGLE_PLAYER, GRF_TWO_PLAYER
from tests.football_raw import raw_observation

SINGLE = RewardModel(TERMS_SINGLE_PLAYER_V1, GRF_SINGLE_PLAYER)
TWO = RewardModel(TERMS_TWO_PLAYER_V1, GRF_TWO_PLAYER)
FIVE = RewardModel(TERMS_5V5_V1, GRF_5V5)


def term(model: RewardModel, spec, style: dict, events: StepEvents, name: str) -> float:
    weights = model.weights(spec.to_vector(style, fill_neutral=True))[0]
    return float((weights * model.values(events))[model.names.index(name)])


def test_a_goal_from_the_asked_zone_outweighs_the_rest_of_the_episode_held_in_style():
    goal = StepEvents(goals_for=1, goal_shot_zone="penalty_area", steps_left=300, match_over=True)
    # R = 3 per-step groups x 0.01 = 0.03; 0.03 x 300 + 1 = 10.
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_penalty_area": 1}, goal, "shot_penalty_area") == pytest.approx(10.0)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_goal_area": 1}, goal, "shot_goal_area") == 0.0
    assert term(TWO, GRF_TWO_PLAYER, {"shot_penalty_area": 1}, goal, "shot_penalty_area") == pytest.approx(10.0)
    late = StepEvents(goals_for=1, goal_shot_zone="goal_area", steps_left=0, match_over=True)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_goal_area": 1}, late, "shot_goal_area") == pytest.approx(1.0)
    shot = StepEvents(shot_zone="goal_area")
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"shot_goal_area": 1}, shot, "shot_goal_area") == pytest.approx(0.2)
    # Holding every per-step style for the 300 steps left pays at most 300 x 0.03 = 9 < 10.
    assert 300 * 0.03 < 10.0


def test_possession_is_paid_both_ways():
    won, lost = StepEvents(possession_won=True), StepEvents(possession_lost=True)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {}, won, "get_possession") == pytest.approx(0.1)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {}, lost, "get_possession") == pytest.approx(-0.1)


def test_area_shaping_is_the_discounted_potential_difference():
    # Back third is x < -1/3. From x = 0.2 to x = 0.1: the distance falls from 0.5333 to 0.4333, over a length of 2.
    step = StepEvents(mean_x=0.1, prev_mean_x=0.2)
    expected = 0.995 * (-0.4333333 / 2.0) - (-0.5333333 / 2.0)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"area_x_back": 1}, step, "shaping_x_back") == pytest.approx(expected)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {}, step, "shaping_x_back") == 0.0
    inside = StepEvents(mean_x=-0.5, prev_mean_x=-0.6)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"area_x_back": 1}, inside, "shaping_x_back") == 0.0
    ended = StepEvents(mean_x=0.1, prev_mean_x=0.2, match_over=True)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"area_x_back": 1}, ended, "shaping_x_back") == pytest.approx(0.5333333 / 2)
    # Area y: the left channel ends at y = -0.14; the pitch is 0.84 wide.
    across = StepEvents(mean_y=0.0, prev_mean_y=0.0)
    assert term(SINGLE, GRF_SINGLE_PLAYER, {"area_y_left": 1}, across, "shaping_y_left") == pytest.approx(
        (1 - 0.995) * 0.14 / 0.84)
    press = StepEvents(mean_x=0.3, prev_mean_x=0.0)
    assert term(TWO, GRF_TWO_PLAYER, {"formation_press": 1}, press, "shaping_formation_press") == pytest.approx(
        0.995 * (-(1 / 3 - 0.3) / 2) + (1 / 3) / 2)


LEFT = [(-1.0, 0.0), (0.0, 0.0), (0.2, 0.05)]
RIGHT = [(1.0, 0.0), (0.5, 0.0), (0.6, 0.05)]


def _events(raws):
    encoder = FeatureEncoder(FeatureLayout(3, 3), 400)
    detector = EventDetector(encoder.spacing)
    out = [detector.step([team_view(raws[0], 0), team_view(raws[0], 1)], match_over=False)]
    return out + [detector.step([team_view(raw, 0), team_view(raw, 1)], match_over=False) for raw in raws[1:]]


def test_hold_and_move_keep_paying_while_our_own_pass_is_in_flight():
    running = [[0] * 10 for _ in range(2)]
    running[0][0] = 1  # player 1 moves (a direction held), no sprint or dribble: a run
    raws = [
        raw_observation(LEFT, RIGHT, owned_team=0, owned_player=1, left_sticky=running),
        raw_observation(LEFT, RIGHT, ball=(0.1, 0.02, 0.1), ball_direction=(0.02, 0.005, 0), owned_team=-1),
        raw_observation(LEFT, RIGHT, ball=(0.2, 0.05, 0.1), owned_team=0, owned_player=2),
    ]
    events = _events(raws)
    carried, flight, received = (step[0] for step in events)
    assert carried.carrier_move == "run" and carried.in_possession
    assert flight.in_possession and not flight.holds_ball and flight.flight_move == "run"
    assert term(TWO, GRF_TWO_PLAYER, {"hold_ball": 1}, flight, "hold_ball") == pytest.approx(0.01)
    assert term(TWO, GRF_TWO_PLAYER, {"move_run": 1}, flight, "move_run") == pytest.approx(0.01)
    assert received.pass_completed and received.in_possession
    assert not events[1][1].in_possession  # the other team never touched it


def test_an_interception_ends_our_possession_and_its_pay():
    raws = [
        raw_observation(LEFT, RIGHT, owned_team=0, owned_player=1),
        raw_observation(LEFT, RIGHT, ball=(0.3, 0.0, 0.1), ball_direction=(0.02, 0, 0), owned_team=-1),
        raw_observation(LEFT, RIGHT, ball=(0.5, 0.0, 0.1), owned_team=1, owned_player=1),
    ]
    ours, theirs = _events(raws)[-1]
    assert not ours.in_possession and ours.possession_lost and theirs.in_possession
    assert term(TWO, GRF_TWO_PLAYER, {"hold_ball": 1}, ours, "hold_ball") == 0.0
    assert term(TWO, GRF_TWO_PLAYER, {}, ours, "get_possession") == pytest.approx(-0.1)


@pytest.mark.parametrize("module_name", ["grf_single_player_v1", "grf_two_player_v1", "grf_5v5_v1"])
def test_v1_envs_pass_the_parallel_api_test_and_name_every_term(module_name):
    import importlib

    from pettingzoo.test import parallel_api_test

    module = importlib.import_module(f"envs.football.{module_name}")
    env = module.parallel_env()
    parallel_api_test(env, num_cycles=30)
    observations, _ = env.reset(seed=3)
    _, _, _, _, infos = env.step({agent: 0 for agent in env.agents})
    names = set(next(iter(infos.values()))["reward_terms"])
    assert {"get_possession", "shot_goal_area", "move_run"} <= names
    assert any(name.startswith("shaping_") for name in names) or "shot_on_target" in names
    env.close()


@pytest.mark.parametrize("version, terms", [(1, TERMS_SINGLE_PLAYER_V1), (2, TERMS_SINGLE_PLAYER_V2)])
def test_trainer_trains_a_v1_or_v2_football_scenario_for_one_update(tmp_path, version, terms):
    from marl.config import TrainConfig
    from marl.trainer import Trainer

    config = TrainConfig.for_scenario(
        "grf-single-player", updates=1, env_version=version,
        **{"critic.per_term": True, "rollout.num_workers": 0, "rollout.envs_per_worker": 1,
           "rollout.trajectory_length": 16, "rollout.batch_size": 16, "network.hidden": 16, "network.style_hidden": 8})
    trainer = Trainer(config, tmp_path, tensorboard=False)
    try:
        trainer.run(progress=False)
        assert trainer.net.value_terms == tuple(t.name for t in terms)
    finally:
        trainer.close()
    assert np.isfinite(trainer.history[-1].loss.value_loss)


def test_the_attack_start_curriculum_moves_only_shot_style_starts_into_the_attacking_part():
    from envs.football import grf_single_player_v1

    shot = GRF_SINGLE_PLAYER.to_vector({"shot_goal_area": 1.0}, fill_neutral=True)
    navigate = GRF_SINGLE_PLAYER.to_vector({"area_y_left": 1.0}, fill_neutral=True)
    env = grf_single_player_v1.parallel_env(attack_start_share=1.0)
    plain = grf_single_player_v1.parallel_env()
    try:
        balls, flags = {}, {}
        for name, style, target in (("shot", shot, env), ("navigate", navigate, env), ("paper", shot, plain)):
            xs = []
            for seed in range(12):
                target.reset(seed=seed, options={"styles": {"team_0": style}})
                xs.append(float(target.raw_observation()["ball"][0]))
                flags.setdefault(name, set()).add(target.curriculum_start)
            balls[name] = np.array(xs)
        assert flags == {"shot": {True}, "navigate": {False}, "paper": {False}}  # what the training log goes by
        assert balls["shot"].min() >= 0.4 - 1e-3 and balls["shot"].max() <= 0.8 + 1e-3
        assert balls["navigate"].min() < 0.4 and balls["paper"].min() < 0.4  # the paper's starts elsewhere
    finally:
        env.close()
        plain.close()
    with pytest.raises(ValueError, match="attack_start_share must lie in"):
        grf_single_player_v1.parallel_env(attack_start_share=1.5)


def test_the_pass_start_curriculum_puts_the_teammate_a_short_pass_away_only_when_passes_are_asked():
    from envs.football import grf_single_player_v1, grf_two_player_v1
    from envs.football.scenarios import NEAR_TEAMMATE

    passing = GRF_TWO_PLAYER.to_vector({"pass": 1.0}, fill_neutral=True)
    holding = GRF_TWO_PLAYER.to_vector({"hold_ball": 1.0}, fill_neutral=True)
    env = grf_two_player_v1.parallel_env(pass_start_share=1.0)
    plain = grf_two_player_v1.parallel_env()
    try:
        gaps, flags = {}, {}
        for name, style, target in (("pass", passing, env), ("hold", holding, env), ("paper", passing, plain)):
            for seed in range(12):
                target.reset(seed=seed, options={"styles": {"team_0": style}})
                ours = target.raw_observation()["left_team"]  # keeper, the player by the ball, the teammate
                gaps.setdefault(name, []).append(float(np.linalg.norm(ours[2] - ours[1])))
                flags.setdefault(name, set()).add(target.curriculum_start)
        assert flags == {"pass": {True}, "hold": {False}, "paper": {False}}  # left out of the training log's effects
        assert min(gaps["pass"]) >= NEAR_TEAMMATE[0] - 0.02 and max(gaps["pass"]) <= NEAR_TEAMMATE[1] + 0.02
        assert max(gaps["hold"]) > 0.4 and max(gaps["paper"]) > 0.4  # anywhere on the pitch otherwise
        # The same seed without the curriculum is the paper's start, whatever the share elsewhere.
        env.reset(seed=3, options={"styles": {"team_0": holding}})
        plain.reset(seed=3, options={"styles": {"team_0": holding}})
        np.testing.assert_array_equal(env.raw_observation()["left_team"], plain.raw_observation()["left_team"])
    finally:
        env.close()
        plain.close()
    with pytest.raises(ValueError, match="has no pass style"):
        grf_single_player_v1.parallel_env(pass_start_share=0.5)
    with pytest.raises(ValueError, match="pass_start_share must lie in"):
        grf_two_player_v1.parallel_env(pass_start_share=-0.1)


@pytest.mark.parametrize("scores, result", [
    ([(1, 0)], 1), ([(1, 0), (1, 1)], 0), ([(1, 0), (1, 1), (2, 1)], 1), ([(0, 1)], -1), ([(0, 1), (1, 1)], 0),
    ([(0, 1), (0, 2), (1, 2), (2, 2), (3, 2)], 1), ([], 0),
])
def test_the_5v5_v1_win_term_is_paid_as_the_lead_changes_and_sums_to_the_result(scores, result):
    paid, before = [], (0, 0)
    for ours, theirs in scores:
        events = StepEvents(goals_for=ours - before[0], goals_against=theirs - before[1], score_margin=ours - theirs)
        paid.append(term(FIVE, GRF_5V5, {"win": 1.0}, events, "win"))
        before = (ours, theirs)
    assert sum(paid) == result
    # Going ahead pays at once, 3,000 steps before the final whistle.
    assert paid[:1] == [] or paid[0] == (1.0 if scores[0][0] > scores[0][1] else -1.0)


def test_the_5v5_v1_style_terms_total_about_one_goal_over_a_match():
    held = StepEvents(in_possession=True)
    assert 3000 * term(FIVE, GRF_5V5, {"hold_ball": 1.0}, held, "hold_ball") == pytest.approx(1.0)
    passed = StepEvents(pass_completed=True)
    assert 100 * term(FIVE, GRF_5V5, {"pass": 1.0}, passed, "pass") == pytest.approx(1.0)
    high = StepEvents(mean_x=1.0)
    assert 3000 * term(FIVE, GRF_5V5, {"formation": 1.0}, high, "formation") == pytest.approx(1.0)
    assert 3000 * term(FIVE, GRF_5V5, {"formation": 0.0}, high, "formation") == pytest.approx(-1.0)
    goal = StepEvents(goals_for=1, score_margin=1)
    assert term(FIVE, GRF_5V5, {"goal": 1.0}, goal, "goal") == pytest.approx(1.0)
    shot = StepEvents(shot_zone="outside")
    assert term(FIVE, GRF_5V5, {"goal": 1.0}, shot, "shot_on_target") == pytest.approx(0.1)
    assert term(FIVE, GRF_5V5, {"goal": 0.0}, shot, "shot_on_target") == 0.0

