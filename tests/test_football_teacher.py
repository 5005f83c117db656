"""The scripted footballers (envs.football.teacher): the single-player one's decisions on crafted states, and
both teachers' drills on the real engine."""

from __future__ import annotations

import numpy as np
import pytest

from envs.football.engine import ACTION_NAMES
from envs.football.metrics import TeamStats
from envs.football.scenarios import SINGLE_PLAYER_V1
from envs.football.team_view import team_view
from envs.football.teacher import PlayerSettings, StylePlayer, direction_action
from envs.styles import GRF_5V5, GRF_SINGLE_PLAYER, GRF_TWO_PLAYER
from tests.football_raw import raw_observation

SPRINT_BIT, DRIBBLE_BIT = 8, 9


class _Pitch:
    """What the teacher reads of an env (its team's view, the style spec, the style), from a crafted observation."""

    spec = GRF_SINGLE_PLAYER
    scenario = SINGLE_PLAYER_V1

    def __init__(self, raw: dict, style: dict[str, float], stats: TeamStats | None = None) -> None:
        self._view = team_view(raw, 0)
        self._style = self.spec.to_vector(style, fill_neutral=True)
        self._stats = stats or TeamStats()  # default: a first step's record

    def team_view(self, team: str):
        assert team == "team_0"
        return self._view

    def style(self, agent: str) -> np.ndarray:
        assert agent == "team_0_player_0"
        return self._style

    def team_stats(self, team: str) -> TeamStats:
        return self._stats


def _act(style, me=(0.0, 0.0), opponent=(0.5, 0.3), ball=None, owns=True, sticky=None, player=None,
         stats=None) -> str:
    """The teacher's action name with our outfield player at ``me`` (holding the ball when ``owns``), ``stats``
    the episode's record so far (default: its first step)."""
    raw = raw_observation(
        left=[(-1.0, 0.0), me], right=[(1.0, 0.0), opponent],
        ball=(*(ball or me), 0.1), owned_team=0 if owns else -1, owned_player=1 if owns else -1,
        left_sticky=[sticky or [0] * 10])
    return ACTION_NAMES[(player or StylePlayer()).act(_Pitch(raw, style, stats))]


def _sticky(*bits: int) -> list[int]:
    row = [0] * 10
    for bit in bits:
        row[bit] = 1
    return row


@pytest.mark.parametrize("dx, dy, name", [(1, 0, "right"), (-1, 0, "left"), (0, -1, "top"), (0, 1, "bottom"),
                                          (1, 1, "bottom_right"), (-1, -1, "top_left")])
def test_direction_actions_follow_the_team_frame(dx, dy, name):
    # +x attacks, +y is gfootball's "bottom" of the screen.
    assert ACTION_NAMES[direction_action(dx, dy)] == name


RIGHT_BIT = 4  # sticky bits 0-7 are the direction actions 1-8


def test_a_carrier_asked_for_a_goal_area_shot_heads_for_goal_and_shoots_only_inside_the_goal_area():
    style = {"shot_goal_area": 1}
    assert _act(style, me=(0.5, 0.0), opponent=(-0.5, 0.3)) == "right"
    assert _act(style, me=(0.8, 0.0), opponent=(-0.5, 0.3)) == "right"  # in the box, not yet the goal area
    # Inside: it faces the goal first, then presses shot.
    assert _act(style, me=(0.93, 0.0), opponent=(-0.5, 0.3)) == "right"
    assert _act(style, me=(0.93, 0.0), opponent=(-0.5, 0.3), sticky=_sticky(RIGHT_BIT)) == "shot"


def test_a_penalty_area_shot_is_taken_in_the_box_before_the_goal_area():
    style = {"shot_penalty_area": 1}
    facing = _sticky(RIGHT_BIT)
    assert _act(style, me=(0.5, 0.0), opponent=(-0.5, 0.3)) == "right"
    assert _act(style, me=(0.84, 0.0), opponent=(-0.5, 0.3), sticky=facing) == "shot"
    assert _act(style, me=(0.93, 0.0), opponent=(-0.5, 0.3), sticky=facing) != "shot"


def test_from_the_edge_of_the_box_the_carrier_shoots_only_when_an_opponent_is_about_to_reach_it():
    style = {"shot_penalty_area": 1}
    facing = _sticky(RIGHT_BIT)
    assert _act(style, me=(0.72, 0.0), opponent=(-0.5, 0.3), sticky=facing) == "right"  # on, nearer the goal
    assert _act(style, me=(0.72, 0.0), opponent=(0.74, 0.02), sticky=facing) == "shot"


def test_after_pressing_shot_the_button_is_released_while_the_kick_plays_out():
    raw = raw_observation(left=[(-1.0, 0.0), (0.84, 0.0)], right=[(1.0, 0.0), (-0.5, 0.3)], ball=(0.84, 0.0, 0.1),
                          owned_team=0, owned_player=1, left_sticky=[_sticky(RIGHT_BIT)])
    player, pitch = StylePlayer(), _Pitch(raw, {"shot_penalty_area": 1})
    names = [ACTION_NAMES[player.act(pitch)] for _ in range(1 + player.settings.shot_release_steps)]
    assert names == ["shot"] + ["right"] * player.settings.shot_release_steps
    assert ACTION_NAMES[player.act(pitch)] == "shot"  # still holding the ball in the zone: again


def test_the_carrier_keeps_clear_of_where_a_defender_can_get_to():
    # Heading for the goal area from (0.3, 0): with nobody near, straight on; with a defender standing
    # where straight on leads, round it, on the side away from it.
    assert _act({"shot_goal_area": 1}, me=(0.3, 0.0), opponent=(-0.5, 0.3)) == "right"
    blocked = StylePlayer(PlayerSettings(clearance_weight=3.0))
    assert _act({"shot_goal_area": 1}, me=(0.3, 0.0), opponent=(0.36, 0.01), player=blocked) in ("top", "top_right")
    assert _act({"shot_goal_area": 1}, me=(0.3, 0.0), opponent=(0.36, -0.01), player=blocked) in ("bottom", "bottom_right")


def test_the_move_type_is_set_before_moving_with_the_ball():
    style = {"area_x_back": 1, "move_dribble": 1}
    assert _act(style) == "dribble"
    assert _act(style, sticky=_sticky(DRIBBLE_BIT)) == "left"  # dribbling: towards the back third
    assert _act({"move_run": 1}, sticky=_sticky(DRIBBLE_BIT)) == "release_dribble"
    assert _act({"move_run": 1}, sticky=_sticky(SPRINT_BIT)) == "release_sprint"  # a carrier never sprints


def test_an_area_is_reached_with_the_ball_and_kept():
    run = {"move_run": 1}
    assert _act({**run, "area_y_left": 1}, me=(0.0, 0.1)) == "top"
    assert _act({**run, "area_x_front": 1, "area_y_right": 1}, me=(0.3, 0.0)) == "bottom_right"
    # In the middle of the asked area the carrier keeps moving, and stays near it.
    name = _act({**run, "area_x_front": 1}, me=(0.7, 0.0))
    assert name not in ("idle", "shot") and "pass" not in name


def test_an_area_without_a_move_type_is_reached_without_the_ball():
    # Nothing asks for the ball: the player sprints to the area's middle and stands there.
    style = {"area_x_back": 1, "area_y_left": 1}
    assert _act(style, me=(-0.3, 0.0), ball=(0.3, 0.0), owns=False) == "sprint"
    assert _act(style, me=(-0.3, 0.0), ball=(0.3, 0.0), owns=False, sticky=_sticky(SPRINT_BIT)) == "top_left"
    assert _act(style, me=(-0.66, -0.27), owns=False, sticky=_sticky(SPRINT_BIT)) == "release_sprint"
    assert _act(style, me=(-0.66, -0.27), owns=False, sticky=_sticky(2)) == "release_direction"
    assert _act(style, me=(-0.66, -0.27), owns=False) == "idle"


def test_a_shot_style_beside_an_asked_area_waits_in_it_until_the_attack_keeps_the_episode_mean_there():
    # The left channel and a penalty-area shot: from (0.4, -0.27) an attack on the box now would leave the
    # episode's mean y near the channel's edge, so the carrier heads for its waiting point (0.45, -0.27)...
    style = {"area_y_left": 1, "shot_penalty_area": 1, "move_run": 1}
    far = (-0.5, 0.3)
    assert _act(style, me=(0.4, -0.27), opponent=far) == "right"
    # ...and after 200 steps at y = -0.3 the attack's steps no longer move the mean out of it: to the box.
    played = TeamStats(steps=200, sum_x=80.0, sum_y=-60.0)
    assert _act(style, me=(0.4, -0.27), opponent=far, stats=played) == "bottom_right"
    # Too late for the attack to end before the episode does: it stays in the channel.
    late = TeamStats(steps=350, sum_x=140.0, sum_y=-105.0)
    assert _act(style, me=(0.4, -0.27), opponent=far, stats=late) == "right"
    # The back third with a shot: the box is too far for any mean to stay back, so the carrier waits on the
    # middle line of the third, whatever the record.
    back = {"area_x_back": 1, "shot_goal_area": 1, "move_run": 1}
    assert _act(back, me=(-0.66, 0.1), opponent=far, stats=TeamStats(steps=100, sum_x=-66.0)) == "top"


def test_with_no_move_type_asked_the_carrier_sprints_within_its_free_share_and_never_with_one():
    far, ran = (-0.5, 0.3), TeamStats(moves={"run": 20, "dribble": 0, "sprint": 0})  # 20 moves, none sprinting
    assert _act({"shot_penalty_area": 1}, me=(0.0, 0.0), opponent=far, stats=ran) == "sprint"
    assert _act({"shot_penalty_area": 1, "move_run": 1}, me=(0.0, 0.0), opponent=far, stats=ran) == "right"
    spent = TeamStats(moves={"run": 50, "dribble": 0, "sprint": 50})  # half its moves were sprints
    assert _act({"shot_penalty_area": 1}, me=(0.0, 0.0), opponent=far, stats=spent) == "right"


def test_without_the_ball_the_player_sprints_to_it_and_stops_sprinting_near_it():
    wants_ball = {"move_run": 1}
    assert _act(wants_ball, me=(0.0, 0.0), ball=(0.3, 0.0), owns=False) == "sprint"
    assert _act(wants_ball, me=(0.0, 0.0), ball=(0.3, 0.0), owns=False, sticky=_sticky(SPRINT_BIT)) == "right"
    assert _act(wants_ball, me=(0.0, 0.0), ball=(0.02, 0.0), owns=False, sticky=_sticky(SPRINT_BIT)) == "release_sprint"


def test_in_the_real_drill_the_player_takes_only_legal_actions_and_keeps_to_the_asked_area():
    """Two single-player drills on the real engine: an area asked without a move type is reached and kept
    (Table 10's mean position), and every action the teacher takes is legal under the env's mask."""
    from envs.football.success import meets
    from marl.adapters import make_adapter

    adapter = make_adapter("grf-single-player", 1)
    style = GRF_SINGLE_PLAYER.to_vector({"area_x_back": 1, "area_y_left": 1}, fill_neutral=True)
    player = StylePlayer()
    try:
        for seed in (5, 6):
            arrays = adapter.reset(seed, "agents", {"team_0": style})
            player.reset()
            while True:
                action = player.act(adapter.env)
                assert arrays.mask[0][action], ACTION_NAMES[action]
                result = adapter.step(np.array([action]))
                arrays = result.arrays
                if result.done:
                    break
            stats = adapter.env.team_stats("team_0")
            assert meets("area_x_back", stats) and meets("area_y_left", stats), (stats.mean_x, stats.mean_y)
    finally:
        adapter.close()


def test_in_the_real_drill_a_shot_style_beside_the_back_third_keeps_the_player_back():
    """On the real engine, the back third with a penalty-area shot and Move Type run: the attack never keeps
    the mean back, so the player holds the ball there; both its area and its move type are met."""
    from envs.football.success import meets
    from marl.adapters import make_adapter

    adapter = make_adapter("grf-single-player", 1)
    style = GRF_SINGLE_PLAYER.to_vector({"area_x_back": 1, "shot_penalty_area": 1, "move_run": 1}, fill_neutral=True)
    player = StylePlayer()
    try:
        adapter.reset(7, "agents", {"team_0": style})
        player.reset()
        while not adapter.step(np.array([player.act(adapter.env)])).done:
            pass
        stats = adapter.env.team_stats("team_0")
        assert meets("area_x_back", stats) and meets("move_run", stats), (stats.mean_x, stats.moves)
        assert stats.shots == 0
    finally:
        adapter.close()


@pytest.mark.parametrize("style, seeds", [({"pass": 1}, (0, 1)), ({"formation_retreat": 1, "hold_ball": 1}, (5,)),
                                          ({"formation_press": 1}, (6,))], ids=["pass", "retreat-hold", "press"])
def test_the_two_player_teacher_passes_holds_and_keeps_its_formation_with_legal_actions(style, seeds):
    """Two-player drills on the real engine: the team teacher meets each asked criterion (more than 10
    completed passes, 80% of the steps on the ball, the outfield mean x in the asked third) and every action
    it gives either agent is legal under that agent's mask."""
    from envs.football.success import episode_succeeded
    from envs.football.teacher import TeamStylePlayer
    from envs.styles import GRF_TWO_PLAYER
    from marl.adapters import make_adapter

    adapter = make_adapter("grf-two-player", 1)
    team = TeamStylePlayer()
    try:
        for seed in seeds:
            arrays = adapter.reset(seed, "agents", {"team_0": GRF_TWO_PLAYER.to_vector(style, fill_neutral=True)})
            team.reset()
            while True:
                actions = team.act(adapter.env)
                assert len(actions) == 2 and all(arrays.mask[k][a] for k, a in enumerate(actions)), actions
                result = adapter.step(np.array(actions))
                arrays = result.arrays
                if result.done:
                    break
            stats = adapter.env.team_stats("team_0")
            assert all(episode_succeeded(style, stats).values()), (seed, stats.passes, stats.hold_steps, stats.mean_x)
    finally:
        adapter.close()


class _Pair(_Pitch):
    """The two-player drill's view of a crafted observation, for the team teacher."""

    spec = GRF_TWO_PLAYER

    def style(self, agent: str) -> np.ndarray:
        return self._style


@pytest.mark.parametrize("opponent_x, passes", [(0.2, True), (0.5, False)], ids=["pressed", "free"])
def test_with_pass_pressure_the_pair_passes_when_an_opponent_comes_near_and_not_by_the_clock(opponent_x, passes):
    """``pass_pressure`` makes the carrier's pass a function of what the policy sees: with an opponent within
    0.25 it presses short pass at once (facing the teammate already), and with none that near it keeps the
    ball however long it has had it."""
    from envs.football.teacher import TeamSettings, TeamStylePlayer

    raw = raw_observation(
        left=[(-1.0, 0.0), (0.0, 0.0), (-0.2, 0.0)], right=[(1.0, 0.0), (opponent_x, 0.1), (0.8, -0.3)],
        ball=(0.0, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=[_sticky(0), [0] * 10])
    team = TeamStylePlayer(TeamSettings(pass_pressure=0.25, hold_pass_pressure=0.1))
    carrier = [ACTION_NAMES[team.act(_Pair(raw, {"pass": 1.0}))[0]] for _ in range(30)]
    assert (carrier[0] == "short_pass") is passes
    assert ("short_pass" in carrier) is passes


def test_with_hold_ball_the_pair_shoots_only_once_the_episodes_possession_is_safe():
    """Hold Ball with a penalty-area shot: in the box, facing the goal, the carrier holds on to the ball until
    the team has had it for 85% of the episode's 400 steps, then shoots."""
    from envs.football.teacher import TeamStylePlayer

    raw = raw_observation(
        left=[(-1.0, 0.0), (0.84, 0.0), (0.5, 0.2)], right=[(1.0, 0.0), (-0.5, 0.3), (-0.6, -0.3)],
        ball=(0.84, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=[_sticky(RIGHT_BIT), [0] * 10])
    style = {"hold_ball": 1.0, "shot_penalty_area": 1.0}
    early = TeamStats(steps=100, hold_steps=90, sum_x=60.0)
    assert ACTION_NAMES[TeamStylePlayer().act(_Pair(raw, style, early))[0]] != "shot"
    safe = TeamStats(steps=350, hold_steps=345, sum_x=210.0)
    assert ACTION_NAMES[TeamStylePlayer().act(_Pair(raw, style, safe))[0]] == "shot"
    # Without Hold Ball it shoots at once.
    assert ACTION_NAMES[TeamStylePlayer().act(_Pair(raw, {"shot_penalty_area": 1.0}, early))[0]] == "shot"


def test_with_a_formation_the_pairs_carrier_attacks_only_when_the_teams_mean_x_stays_in_its_third():
    from envs.football.teacher import TeamStylePlayer

    raw = raw_observation(
        left=[(-1.0, 0.0), (0.1, 0.0), (0.0, 0.2)], right=[(1.0, 0.0), (-0.5, 0.3), (-0.6, -0.3)],
        ball=(0.1, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=[[0] * 10, [0] * 10])
    def carrier(style, stats=None):
        return ACTION_NAMES[TeamStylePlayer().act(_Pair(raw, style, stats))[0]]
    # Retreat: no attack keeps the team's mean x in the back third, so the carrier takes the ball back.
    assert carrier({"formation_retreat": 1.0, "shot_goal_area": 1.0, "move_run": 1.0}) == "left"
    # Balanced, after 200 steps on the halfway line: an attack now keeps the mean in the middle third.
    played = TeamStats(steps=200, sum_x=0.0)
    assert carrier({"formation_balanced": 1.0, "shot_goal_area": 1.0, "move_run": 1.0}, played) == "right"


class _Squad(_Pitch):
    """A 5v5 team's view of a crafted observation, for the squad teacher."""

    spec = GRF_5V5
    teams = ("team_0",)


def test_a_pass_the_engine_does_not_play_is_given_up_and_the_carrier_attacks_again():
    """With Pass 1 the carrier looks for a pass after 6 steps on the ball, faces the one teammate in range
    and presses short pass, then keeps the pass's direction while the ball leaves. If the engine does not play
    it (the ball stays at its feet), the pass is given up after ``pass_timeout`` steps and the carrier attacks
    for 6 steps before it looks again: kept running the pass's way, it had carried the ball into its own goal
    from the kick-off in development matches."""
    from envs.football.teacher import SquadSettings, SquadStylePlayer

    facing_mate = _sticky(0)  # the left direction (toward the one teammate in range) is held
    raw = raw_observation(  # in our own half, where a pass may go back
        left=[(-1.0, 0.0), (-0.1, 0.0), (-0.3, 0.0), (-0.8, 0.3), (-0.8, -0.3)],
        right=[(1.0, 0.0), (0.6, 0.3), (0.6, -0.3), (0.7, 0.35), (0.7, -0.35)],
        ball=(-0.1, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=[facing_mate] + [[0] * 10] * 3)
    pitch = _Squad(raw, {"pass": 1.0, "hold_ball": 0.25, "goal": 1.0})  # 6 x 0.875 (hold_pass)
    settings = SquadSettings()
    team = SquadStylePlayer(settings)
    carrier = [ACTION_NAMES[team.act(pitch)[0]] for _ in range(6 + settings.pass_timeout + 6)]
    assert carrier[:5] == ["right"] * 5  # toward the penalty area
    assert carrier[5] == "short_pass"
    assert carrier[6:6 + settings.pass_timeout] == ["left"] * settings.pass_timeout
    assert carrier[6 + settings.pass_timeout:] == ["right"] * 5 + ["short_pass"]


def _squad_carrier(style: dict[str, float], opponent=(0.7, 0.3), stats: TeamStats | None = None) -> str:
    """The squad carrier's action at the centre spot, its teammates behind it, ``opponent`` the nearest."""
    from envs.football.teacher import SquadStylePlayer

    raw = raw_observation(
        left=[(-1.0, 0.0), (0.0, 0.0), (-0.2, 0.2), (-0.3, -0.2), (-0.5, 0.0)],
        right=[(1.0, 0.0), opponent, (0.6, -0.3), (0.7, 0.35), (0.7, -0.35)],
        ball=(0.0, 0.0, 0.1), owned_team=0, owned_player=1)
    return ACTION_NAMES[SquadStylePlayer().act(_Squad(raw, style, stats))[0]]


_NO_MOVE = {"move_run": 0.0, "move_dribble": 0.0, "move_sprint": 0.0, "pass": 0.0, "goal": 1.0}


def test_the_squad_carrier_sprints_within_its_free_share_only_when_no_move_type_is_asked():
    """After 10 running moves, with no Move Type asked the carrier starts a sprint (so that running does not hold
    the 80% that Move Type run's criterion asks unasked); with run asked it keeps running at the goal."""
    played = TeamStats(moves={"run": 10, "dribble": 0, "sprint": 0})
    assert _squad_carrier(_NO_MOVE, stats=played) == "sprint"
    assert _squad_carrier({**_NO_MOVE, "move_run": 1.0}, stats=played) == "right"


@pytest.mark.parametrize("ahead", [0.08, 0.1, 0.12, 0.15])
def test_at_hold_ball_1_the_squad_carrier_steers_around_an_opponent_it_runs_at_below(ahead):
    """An opponent ``ahead`` of the carrier on its way to the goal: at Hold Ball 0 and 0.5 it runs straight on
    (the team's clearance weight 0.3), at 1 it turns away (``hold_clearance``: 0.1 at weight 2)."""
    style = {**_NO_MOVE, "move_run": 1.0}
    for hold in (0.0, 0.5):
        assert _squad_carrier({**style, "hold_ball": hold}, opponent=(ahead, 0.0)) == "right"
    assert _squad_carrier({**style, "hold_ball": 1.0}, opponent=(ahead, 0.0)) != "right"


def test_attacking_in_the_opponents_half_the_squad_carrier_passes_forward_only_unless_pressed():
    """With Pass 1 and Hold Ball 0.25 (6 x 0.875 steps) the carrier looks for a pass on its 6th step. From our own
    half it passes back to the one teammate in range (its 6th action turns to it); from the opponents' half, the
    same teammate 0.2 behind it, it carries on toward the box instead, unless an opponent presses it."""
    assert _squad_actions(-0.1, 1.0, 0.25, 6)[-1] == "left"  # turning to the teammate behind, to pass
    assert _squad_actions(0.1, 1.0, 0.25, 6)[-1] == "right"
    assert _squad_actions(0.1, 1.0, 0.25, 6, opponent=(0.14, 0.0))[-1] == "left"


def _squad_actions(carrier_x: float, passing: float, hold: float, steps: int, opponent=(0.6, 0.3)) -> list[str]:
    """The squad carrier's first ``steps`` actions at (carrier_x, 0), one teammate 0.2 behind it in range."""
    from envs.football.teacher import SquadStylePlayer

    raw = raw_observation(
        left=[(-1.0, 0.0), (carrier_x, 0.0), (carrier_x - 0.2, 0.0), (-0.8, 0.3), (-0.8, -0.3)],
        right=[(1.0, 0.0), opponent, (0.6, -0.3), (0.7, 0.35), (0.7, -0.35)],
        ball=(carrier_x, 0.0, 0.1), owned_team=0, owned_player=1)
    team, pitch = SquadStylePlayer(), _Squad(raw, {"pass": passing, "hold_ball": hold, "goal": 1.0})
    return [ACTION_NAMES[team.act(pitch)[0]] for _ in range(steps)]


@pytest.mark.parametrize("hold, due", [(0.0, 2), (0.25, 6), (0.5, 9), (1.0, 12)])
def test_hold_ball_sets_how_long_the_squad_carrier_keeps_the_ball_before_it_passes(hold, due):
    """At Pass 1 (6 steps) times ``hold_pass``, 0.25 / 1.5 / 2 at Hold Ball 0 / 0.5 / 1 and in proportion between:
    the carrier turns to its teammate on its 2nd, 9th and 12th step (the 6th at Hold Ball 0.25: 6 x 0.875)."""
    actions = _squad_actions(-0.1, 1.0, hold, 14)
    assert actions.index("left") == due - 1
    assert actions[:due - 1] == ["right"] * (due - 1)


def test_with_no_shot_type_asked_the_squad_shoots_from_outside_the_box_and_with_one_from_its_zone():
    """Facing the goal at x 0.65, just outside the penalty area: with Goal 1 and no Shot Type asked the carrier
    shoots (so that neither zone's shots count unasked); with the penalty area asked it carries on into it."""
    from envs.football.teacher import SquadStylePlayer

    def action(style: dict[str, float]) -> str:
        raw = raw_observation(
            left=[(-1.0, 0.0), (0.65, 0.0), (0.3, 0.2), (0.3, -0.2), (0.0, 0.0)],
            right=[(1.0, 0.0), (0.2, 0.3), (0.2, -0.3), (0.1, 0.35), (0.1, -0.35)],
            ball=(0.65, 0.0, 0.1), owned_team=0, owned_player=1, left_sticky=[_sticky(RIGHT_BIT)] + [[0] * 10] * 3)
        return ACTION_NAMES[SquadStylePlayer().act(_Squad(raw, style))[0]]

    style = {**_NO_MOVE, "move_run": 1.0, "shot_goal_area": 0.0, "shot_penalty_area": 0.0}
    assert action(style) == "shot"
    assert action({**style, "shot_penalty_area": 1.0}) == "right"


def _short_5v5_v1(monkeypatch, steps: int) -> None:
    import dataclasses

    from envs.football.scenarios import FIVE_V_FIVE_V1, episode_plan

    monkeypatch.setattr(episode_plan(FIVE_V_FIVE_V1), "scenario", dataclasses.replace(FIVE_V_FIVE_V1, game_duration=steps))


def test_the_5v5_teacher_plays_both_teams_in_self_play_with_legal_actions(monkeypatch):
    """In self-play the teacher gives each of the 8 agents an action that its mask allows, each team from its
    own side of the pitch; with Pass 1 both teams pass."""
    from envs.football.teacher import SquadTeacher
    from marl.adapters import make_adapter
    from marl.imitation import teacher_actions

    _short_5v5_v1(monkeypatch, 500)
    adapter = make_adapter("grf-5v5", 1)
    teacher = SquadTeacher()
    style = GRF_5V5.to_vector({"pass": 1.0}, fill_neutral=True)
    try:
        arrays = adapter.reset(0, "agents", {"team_0": style, "team_1": style})
        teacher.reset()
        while True:
            actions = teacher_actions(teacher, adapter.env, adapter.n_slots)
            assert all(arrays.mask[k][a] for k, a in enumerate(actions)), actions
            result = adapter.step(actions)
            arrays = result.arrays
            if result.done:
                break
        metrics = result.summary.metrics
        assert metrics["team_0"]["passes"] > 0 and metrics["team_1"]["passes"] > 0, metrics
    finally:
        adapter.close()


def test_the_5v5_teacher_against_the_builtin_ai_follows_formation_and_pass(monkeypatch):
    """Against the built-in AI (team_0's 4 agents; ``teacher_actions`` fills the other 4 slots with idle) the
    team stands higher at Formation 1 than at 0 and passes more at Pass 1 than at 0, in 400-step matches."""
    from envs.football.teacher import SquadTeacher
    from marl.adapters import make_adapter
    from marl.imitation import teacher_actions

    _short_5v5_v1(monkeypatch, 400)
    adapter = make_adapter("grf-5v5", 1)
    teacher = SquadTeacher()

    def play(style: dict[str, float]) -> dict:
        arrays = adapter.reset(3, "builtin:0.05", {"team_0": GRF_5V5.to_vector(style, fill_neutral=True)})
        teacher.reset()
        while True:
            actions = teacher_actions(teacher, adapter.env, adapter.n_slots)
            assert list(actions[4:]) == [0] * 4 and all(arrays.mask[k][a] for k, a in enumerate(actions[:4]))
            result = adapter.step(actions)
            arrays = result.arrays
            if result.done:
                return result.summary.metrics["team_0"]

    try:
        deep, high = play({"formation": 0.0}), play({"formation": 1.0})
        assert high["formation"] > deep["formation"] + 0.1, (deep["formation"], high["formation"])
        few, many = play({"pass": 0.0}), play({"pass": 1.0})
        assert many["passes"] > few["passes"] + 3, (few["passes"], many["passes"])
    finally:
        adapter.close()
