"""Events, reward terms and success criteria on crafted sequences of raw observations."""

from __future__ import annotations

import math

import pytest

from envs.football.events import EventDetector, StepEvents
from envs.football.features import FeatureEncoder, FeatureLayout
from envs.football.metrics import TeamStats
from envs.football.rewards import TERMS_5V5, TERMS_SINGLE_PLAYER, TERMS_TWO_PLAYER, RewardModel
from envs.football.success import CRITERIA, episode_succeeded, meets
from envs.football.team_view import team_view
from envs.styles import GRF_5V5, GRF_SINGLE_PLAYER, GRF_TWO_PLAYER
from tests.football_raw import raw_observation

LEFT = [(-1.0, 0.0), (0.0, 0.0), (0.2, 0.05), (-0.3, 0.1), (-0.3, -0.1)]
RIGHT = [(1.0, 0.0), (0.1, 0.0), (0.3, 0.05), (0.4, 0.1), (0.4, -0.1)]


def run(raws: list[dict]) -> list[list[StepEvents]]:
    """Events of every step after the first observation, for (left, right)."""
    encoder = FeatureEncoder(FeatureLayout(len(raws[0]["left_team"]), len(raws[0]["right_team"])), 3000)
    detector = EventDetector(encoder.spacing)
    detector.step([team_view(raws[0], 0), team_view(raws[0], 1)], match_over=False)
    return [detector.step([team_view(raw, 0), team_view(raw, 1)], match_over=False) for raw in raws[1:]]


def term(model: RewardModel, style: dict, events: StepEvents, name: str) -> float:
    weights = model.weights(model_spec(model).to_vector(style, fill_neutral=True))[0]
    return float((weights * model.values(events))[model.names.index(name)])


def model_spec(model: RewardModel):
    return {TERMS_5V5: GRF_5V5, TERMS_SINGLE_PLAYER: GRF_SINGLE_PLAYER, TERMS_TWO_PLAYER: GRF_TWO_PLAYER}[model.terms]


FIVE = RewardModel(TERMS_5V5, GRF_5V5)


def test_completed_pass_rewards_the_passing_team():
    raws = [
        raw_observation(LEFT, RIGHT, ball=(0.0, 0.0, 0.1), owned_team=0, owned_player=1),
        raw_observation(LEFT, RIGHT, ball=(0.1, 0.02, 0.1), ball_direction=(0.02, 0.005, 0), owned_team=-1),
        raw_observation(LEFT, RIGHT, ball=(0.2, 0.05, 0.1), owned_team=0, owned_player=2),
    ]
    events = run(raws)
    left, right = events[-1]
    assert left.pass_completed and not right.pass_completed
    assert term(FIVE, {"pass": 1.0}, left, "pass") == pytest.approx(0.02)
    assert term(FIVE, {"pass": 0.5}, left, "pass") == pytest.approx(0.01)
    assert term(FIVE, {"pass": 0.0}, left, "pass") == 0.0
    assert not (left.possession_won or left.possession_lost)


def test_shot_from_the_goal_area_is_placed_there():
    shooter = [(-1.0, 0.0), (0.93, 0.02), (0.2, 0.05), (-0.3, 0.1), (-0.3, -0.1)]
    raws = [
        raw_observation(shooter, RIGHT, ball=(0.93, 0.02, 0.1), owned_team=0, owned_player=1),
        raw_observation(shooter, RIGHT, ball=(0.95, 0.02, 0.2), ball_direction=(0.06, 0.0, 0.3), owned_team=-1),
    ]
    left, right = run(raws)[-1]
    assert left.shot_zone == "goal_area" and right.shot_zone is None
    assert term(FIVE, {"shot_goal_area": 1.0}, left, "shot_goal_area") == pytest.approx(0.1)
    assert term(FIVE, {"shot_goal_area": 1.0}, left, "shot_penalty_area") == 0.0


def test_slow_or_wide_releases_are_not_shots():
    shooter = [(-1.0, 0.0), (0.8, 0.1), (0.2, 0.05), (-0.3, 0.1), (-0.3, -0.1)]
    start = raw_observation(shooter, RIGHT, ball=(0.8, 0.1, 0.1), owned_team=0, owned_player=1)
    slow = raw_observation(shooter, RIGHT, ball=(0.81, 0.1, 0.1), ball_direction=(0.01, 0.0, 0), owned_team=-1)
    wide = raw_observation(shooter, RIGHT, ball=(0.85, 0.1, 0.1), ball_direction=(0.05, 0.05, 0), owned_team=-1)
    aimed = raw_observation(shooter, RIGHT, ball=(0.85, 0.1, 0.1), ball_direction=(0.06, -0.03, 0), owned_team=-1)
    assert run([start, slow])[-1][0].shot_zone is None
    assert run([start, wide])[-1][0].shot_zone is None
    assert run([start, aimed])[-1][0].shot_zone == "penalty_area"


def test_goal_rewards_scorer_and_penalises_the_conceding_team():
    raws = [raw_observation(LEFT, RIGHT, score=(0, 0)), raw_observation(LEFT, RIGHT, score=(1, 0))]
    left, right = run(raws)[-1]
    assert (left.goals_for, right.goals_against) == (1, 1)
    assert term(FIVE, {"goal": 1.0}, left, "goal") == pytest.approx(1.0)
    assert term(FIVE, {"lose_goal": 0.5}, right, "lose_goal") == pytest.approx(-0.5)
    assert term(FIVE, {"lose_goal": 0.5}, left, "lose_goal") == 0.0


def test_possession_change_in_play_and_not_at_a_restart():
    raws = [
        raw_observation(LEFT, RIGHT, owned_team=1, owned_player=2),
        raw_observation(LEFT, RIGHT, owned_team=-1),
        raw_observation(LEFT, RIGHT, owned_team=0, owned_player=3),
    ]
    left, right = run(raws)[-1]
    assert left.possession_won and right.possession_lost
    assert term(FIVE, {"get_possession": 1.0}, left, "get_possession") == pytest.approx(0.05)
    assert term(FIVE, {"get_possession": 1.0}, right, "get_possession") == pytest.approx(-0.05)
    throw_in = [raws[0], raw_observation(LEFT, RIGHT, owned_team=0, owned_player=3, game_mode=5)]
    left, right = run(throw_in)[-1]
    assert not left.possession_won and not right.possession_lost


def test_right_team_events_are_in_its_own_frame():
    # The right team attacks towards x = -1: a shot from near the left goal is its goal-area shot.
    shooter = [(1.0, 0.0), (-0.93, -0.02), (0.2, 0.05), (0.3, 0.1), (0.3, -0.1)]
    raws = [
        raw_observation(LEFT, shooter, ball=(-0.93, -0.02, 0.1), owned_team=1, owned_player=1),
        raw_observation(LEFT, shooter, ball=(-0.95, -0.02, 0.2), ball_direction=(-0.06, 0.0, 0.3), owned_team=-1),
    ]
    left, right = run(raws)[-1]
    assert right.shot_zone == "goal_area" and left.shot_zone is None


def test_carrier_move_type_from_sticky_actions():
    sticky_run = [[0, 0, 0, 0, 1, 0, 0, 0, 0, 0]] + [[0] * 10] * 3
    sticky_dribble = [[0, 0, 0, 0, 1, 0, 0, 0, 0, 1]] + [[0] * 10] * 3
    sticky_sprint = [[0, 0, 0, 0, 1, 0, 0, 0, 1, 0]] + [[0] * 10] * 3
    standing = [[0, 0, 0, 0, 0, 0, 0, 0, 0, 1]] + [[0] * 10] * 3
    for sticky, kind in ((sticky_run, "run"), (sticky_dribble, "dribble"), (sticky_sprint, "sprint"), (standing, None)):
        raw = raw_observation(LEFT, RIGHT, owned_team=0, owned_player=1, left_sticky=sticky)
        left, _ = run([raw, raw])[-1]
        assert left.carrier_move == kind
    raw = raw_observation(LEFT, RIGHT, owned_team=0, owned_player=1, left_sticky=sticky_dribble)
    left, _ = run([raw, raw])[-1]
    assert term(FIVE, {"move_dribble": 1.0}, left, "move_dribble") == pytest.approx(0.001)
    assert term(FIVE, {"move_dribble": 1.0}, left, "move_run") == 0.0


def test_formation_and_spacing_pull_both_ways_around_neutral():
    high = [(-1.0, 0.0), (0.5, 0.0), (0.6, 0.2), (0.5, -0.2), (0.4, 0.0)]
    raw = raw_observation(high, RIGHT)
    left, _ = run([raw, raw])[-1]
    assert left.mean_x == pytest.approx(0.5)
    assert term(FIVE, {"formation": 1.0}, left, "formation") == pytest.approx(0.001 * 0.5)
    assert term(FIVE, {"formation": 0.0}, left, "formation") == pytest.approx(-0.001 * 0.5)
    assert term(FIVE, {"formation": 0.5}, left, "formation") == 0.0
    # Outfield spacing by hand: the mean of the six pairwise distances, minus the 0.35 reference.
    pairs = [(0.1, 0.2), (0.0, 0.2), (0.1, 0.0), (0.1, 0.4), (0.2, 0.2), (0.1, 0.2)]
    spread = sum(math.hypot(dx, dy) for dx, dy in pairs) / 6 - 0.35
    assert spread == pytest.approx(-0.109605, abs=1e-6)
    assert term(FIVE, {"spacing": 1.0}, left, "spacing") == pytest.approx(0.002 * spread)
    assert term(FIVE, {"spacing": 0.0}, left, "spacing") == pytest.approx(-0.002 * spread)


def test_small_scenario_area_and_formation_terms():
    single = RewardModel(TERMS_SINGLE_PLAYER, GRF_SINGLE_PLAYER)
    raw = raw_observation([(-1.0, 0.0), (0.6, -0.3)], [(1.0, 0.0), (0.0, 0.0)])
    left, _ = run([raw, raw])[-1]
    assert term(single, {"area_x_front": 1}, left, "area_x_front") == pytest.approx(0.01)
    assert term(single, {"area_x_back": 1}, left, "area_x_back") == 0.0
    assert term(single, {"area_y_left": 1}, left, "area_y_left") == pytest.approx(0.01)
    assert term(single, {"area_y_left": 0}, left, "area_y_left") == 0.0
    two = RewardModel(TERMS_TWO_PLAYER, GRF_TWO_PLAYER)
    raw = raw_observation([(-1.0, 0.0), (-0.6, 0.0), (-0.5, 0.1)], [(1.0, 0.0), (0.0, 0.0), (0.1, 0.0)],
                          owned_team=0, owned_player=1)
    left, _ = run([raw, raw])[-1]
    assert term(two, {"formation_retreat": 1}, left, "formation_retreat") == pytest.approx(0.01)
    assert term(two, {"formation_press": 1}, left, "formation_press") == 0.0
    assert term(two, {"hold_ball": 1}, left, "hold_ball") == pytest.approx(0.01)


def test_small_scenario_goal_from_the_target_zone_earns_the_bonus():
    single = RewardModel(TERMS_SINGLE_PLAYER, GRF_SINGLE_PLAYER)
    events = StepEvents(goals_for=1, goal_shot_zone="penalty_area")
    assert term(single, {"shot_penalty_area": 1}, events, "shot_penalty_area") == pytest.approx(0.2 * 5.0)
    assert term(single, {"shot_goal_area": 1}, events, "shot_goal_area") == 0.0
    assert term(single, {}, events, "goal") == pytest.approx(0.1)  # basic term, whatever the style
    assert term(single, {}, StepEvents(goals_against=1), "lose_goal") == pytest.approx(-1.0)
    assert term(single, {}, StepEvents(possession_won=True), "get_possession") == pytest.approx(1.0)


# ------------------------------------------------------------ success criteria
def stats_from(events: list[StepEvents]) -> TeamStats:
    stats = TeamStats()
    for e in events:
        stats.update(e)
    return stats


@pytest.mark.parametrize("param,passing,failing", [
    ("area_x_front", [StepEvents(mean_x=0.6)] * 10, [StepEvents(mean_x=0.6)] * 4 + [StepEvents(mean_x=-0.9)] * 6),
    ("area_x_middle", [StepEvents(mean_x=0.1)] * 10, [StepEvents(mean_x=0.5)] * 10),
    ("area_x_back", [StepEvents(mean_x=-0.7)] * 10, [StepEvents(mean_x=0.0)] * 10),
    ("area_y_left", [StepEvents(mean_y=-0.3)] * 10, [StepEvents(mean_y=0.0)] * 10),
    ("area_y_centre", [StepEvents(mean_y=0.05)] * 10, [StepEvents(mean_y=0.3)] * 10),
    ("area_y_right", [StepEvents(mean_y=0.3)] * 10, [StepEvents(mean_y=-0.3)] * 10),
    ("formation_press", [StepEvents(mean_x=0.5)] * 10, [StepEvents(mean_x=0.2)] * 10),
    ("formation_balanced", [StepEvents(mean_x=0.2)] * 10, [StepEvents(mean_x=0.5)] * 10),
    ("formation_retreat", [StepEvents(mean_x=-0.5)] * 10, [StepEvents(mean_x=-0.2)] * 10),
    ("shot_goal_area", [StepEvents(goals_for=1, goal_shot_zone="goal_area")],
     [StepEvents(shot_zone="goal_area"), StepEvents(goals_for=1, goal_shot_zone="penalty_area")]),
    ("shot_penalty_area", [StepEvents(goals_for=1, goal_shot_zone="penalty_area")], [StepEvents(shot_zone="penalty_area")]),
    ("move_dribble", [StepEvents(carrier_move="dribble")] * 8 + [StepEvents(carrier_move="run")] * 2,
     [StepEvents(carrier_move="dribble")] * 7 + [StepEvents(carrier_move="run")] * 3),
    ("move_run", [StepEvents(carrier_move="run")] * 5, [StepEvents()] * 5),
    ("hold_ball", [StepEvents(holds_ball=True)] * 8 + [StepEvents()] * 2,
     [StepEvents(holds_ball=True)] * 7 + [StepEvents()] * 3),
    ("pass", [StepEvents(pass_completed=True)] * 11, [StepEvents(pass_completed=True)] * 10),
])
def test_success_criteria_pass_and_fail(param, passing, failing):
    assert meets(param, stats_from(passing))
    assert not meets(param, stats_from(failing))


def test_instruction_succeeds_only_when_every_target_does():
    stats = stats_from([StepEvents(carrier_move="dribble", goals_for=1, goal_shot_zone="goal_area")])
    verdicts = episode_succeeded({"move_dribble": 1, "shot_goal_area": 1, "move_run": 0}, stats)
    assert verdicts == {"move_dribble": True, "shot_goal_area": True}
    assert not all(episode_succeeded({"move_run": 1, "shot_goal_area": 1}, stats).values())
    with pytest.raises(ValueError, match="no success criterion"):
        meets("speed", stats)


# Table 10's meta-behaviours of each small scenario, as style parameters.
TABLE_10 = {
    "single": {"area_x_back", "area_x_middle", "area_x_front", "area_y_left", "area_y_centre", "area_y_right",
               "shot_goal_area", "shot_penalty_area", "move_run", "move_dribble"},
    "two": {"hold_ball", "pass", "formation_retreat", "formation_balanced", "formation_press", "shot_goal_area",
            "shot_penalty_area", "move_run", "move_dribble"},
}


@pytest.mark.parametrize("key,spec,terms", [("single", GRF_SINGLE_PLAYER, TERMS_SINGLE_PLAYER),
                                            ("two", GRF_TWO_PLAYER, TERMS_TWO_PLAYER)], ids=["single", "two"])
def test_every_small_scenario_style_has_a_criterion_and_a_reward_term(key, spec, terms):
    assert set(spec.names) == TABLE_10[key]
    assert TABLE_10[key] <= set(CRITERIA)
    styled = {term.name: term.style_param for term in terms if term.style_param}
    assert set(styled.values()) == TABLE_10[key] and all(name == param for name, param in styled.items())
    assert {term.name for term in terms if not term.style_param} == {"goal", "lose_goal", "get_possession"}


def test_neutral_style_halves_float_terms_and_silences_directions_and_options():
    weights = dict(zip(FIVE.names, FIVE.weights(GRF_5V5.neutral())[0]))
    assert weights["goal"] == pytest.approx(0.5) and weights["lose_goal"] == pytest.approx(-0.5)
    assert weights["formation"] == 0.0 and weights["spacing"] == 0.0
    assert weights["shot_goal_area"] == 0.0 and weights["move_sprint"] == 0.0


SMALL_TRIGGERS = {
    "area_x_front": StepEvents(mean_x=0.7), "area_x_middle": StepEvents(mean_x=0.0),
    "area_x_back": StepEvents(mean_x=-0.7), "area_y_left": StepEvents(mean_y=-0.3),
    "area_y_centre": StepEvents(mean_y=0.0), "area_y_right": StepEvents(mean_y=0.3),
    "formation_retreat": StepEvents(mean_x=-0.7), "formation_balanced": StepEvents(mean_x=0.0),
    "formation_press": StepEvents(mean_x=0.7), "hold_ball": StepEvents(holds_ball=True),
    "pass": StepEvents(pass_completed=True), "shot_goal_area": StepEvents(shot_zone="goal_area"),
    "shot_penalty_area": StepEvents(shot_zone="penalty_area"), "move_run": StepEvents(carrier_move="run"),
    "move_dribble": StepEvents(carrier_move="dribble"),
}
# For each trigger, an event that must leave the term at zero.
SMALL_QUIET = {
    "area_x_front": StepEvents(mean_x=0.0), "area_x_middle": StepEvents(mean_x=0.7),
    "area_x_back": StepEvents(mean_x=0.0), "area_y_left": StepEvents(mean_y=0.3),
    "area_y_centre": StepEvents(mean_y=0.3), "area_y_right": StepEvents(mean_y=-0.3),
    "formation_retreat": StepEvents(mean_x=0.0), "formation_balanced": StepEvents(mean_x=-0.7),
    "formation_press": StepEvents(mean_x=0.0), "hold_ball": StepEvents(), "pass": StepEvents(),
    "shot_goal_area": StepEvents(shot_zone="penalty_area"), "shot_penalty_area": StepEvents(shot_zone="outside"),
    "move_run": StepEvents(carrier_move="dribble"), "move_dribble": StepEvents(carrier_move="run"),
}


# Table 5's scales in the small scenarios (the docstring of envs/football/rewards.py).
SMALL_SCALES = {
    **{f"area_{axis}_{area}": 0.01 for axis, areas in (("x", ("back", "middle", "front")), ("y", ("left", "centre", "right")))
       for area in areas},
    **{f"formation_{kind}": 0.01 for kind in ("retreat", "balanced", "press")},
    "hold_ball": 0.01, "pass": 0.2, "shot_goal_area": 0.2, "shot_penalty_area": 0.2, "move_run": 0.01,
    "move_dribble": 0.01,
}


@pytest.mark.parametrize("spec,terms", [(GRF_SINGLE_PLAYER, TERMS_SINGLE_PLAYER), (GRF_TWO_PLAYER, TERMS_TWO_PLAYER)],
                         ids=["single", "two"])
def test_every_small_scenario_style_term_fires_only_when_switched_on(spec, terms):
    model = RewardModel(terms, spec)
    for name in spec.names:
        scale = SMALL_SCALES[name]
        assert term(model, {name: 1}, SMALL_TRIGGERS[name], name) == pytest.approx(scale), name
        assert term(model, {name: 0}, SMALL_TRIGGERS[name], name) == 0.0, name
        assert term(model, {name: 1}, SMALL_QUIET[name], name) == 0.0, name


# ------------------------------------------------------------ range boundaries
# One rule (envs/football/pitch.py, docs/football.md): an inner boundary belongs to the range on its
# +x / +y side; the pitch's edges are inside the outer ranges; off the pitch is in no range.
THIRD, CHANNEL = 1.0 / 3.0, 0.42 / 3.0
BOUNDARY_CASES = [  # (axis, value, the one range it lies in, or None)
    ("x", -1.0, "back"), ("x", -THIRD - 1e-9, "back"), ("x", -THIRD, "middle"), ("x", THIRD - 1e-9, "middle"),
    ("x", THIRD, "front"), ("x", 1.0, "front"), ("x", 1.0 + 1e-6, None), ("x", -1.0 - 1e-6, None),
    ("y", -0.42, "left"), ("y", -CHANNEL - 1e-9, "left"), ("y", -CHANNEL, "centre"), ("y", CHANNEL - 1e-9, "centre"),
    ("y", CHANNEL, "right"), ("y", 0.42, "right"), ("y", 0.42 + 1e-6, None),
]
AREAS = {"x": ("back", "middle", "front"), "y": ("left", "centre", "right")}
FORMATION = {"back": "formation_retreat", "middle": "formation_balanced", "front": "formation_press"}


@pytest.mark.parametrize("axis,value,inside", BOUNDARY_CASES, ids=lambda v: f"{v:.10g}" if isinstance(v, float) else str(v))
def test_each_boundary_lies_in_one_range_for_rewards_and_criteria_alike(axis, value, inside):
    single = RewardModel(TERMS_SINGLE_PLAYER, GRF_SINGLE_PLAYER)
    two = RewardModel(TERMS_TWO_PLAYER, GRF_TWO_PLAYER)
    events = StepEvents(**{f"mean_{axis}": value})
    stats = stats_from([events] * 3)
    for area in AREAS[axis]:
        name = f"area_{axis}_{area}"
        expected = area == inside
        assert term(single, {name: 1}, events, name) == pytest.approx(0.01 if expected else 0.0), name
        assert meets(name, stats) is expected, name
        if axis == "x":
            formation = FORMATION[area]
            assert term(two, {formation: 1}, events, formation) == pytest.approx(0.01 if expected else 0.0), formation
            assert meets(formation, stats) is expected, formation
