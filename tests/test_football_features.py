"""The Table 4 features, action masks and global state against references built from crafted raw observations.

Two kinds of reference: a plain-Python encoder written here from the
normalisation rules of ``docs/football.md`` (it reads the raw observation
itself, mirroring the right side by hand, and shares no code with
``envs/football/features.py``), and values written out by hand for one 5v5
situation. The group offsets are written out too, so a group that moves,
grows or shrinks fails here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from envs.football.features import FeatureEncoder, FeatureLayout
from envs.football.team_view import team_view
from tests.football_raw import raw_observation

# Table 4 group sizes for n players a side: (name, size).
def _groups(n: int) -> list[tuple[str, int]]:
    return [("controlling_player", 19), ("ball", 18), ("teammates", 9 * (n - 1)), ("nearest_teammate", 9),
            ("opponents", 9 * n), ("nearest_opponent", 9), ("available_actions", 19), ("match_state", 10),
            ("offside", 2 * n), ("cards", 4 * n), ("sticky_actions", 10), ("distance_to_ball", 2 * n - 1),
            ("active_area", 6), ("team_spacing", 1 if n >= 3 else 0)]


def _offsets(n: int) -> dict[str, int]:
    out, start = {}, 0
    for name, size in _groups(n):
        out[name] = start
        start += size
    return out


DURATION = 400
# Sticky bits in the raw (left) frame -> the right team's own frame: a pitch turned by 180 degrees
# swaps left/right, top-left/bottom-right, top/bottom, top-right/bottom-left.
MIRRORED_DIRECTION = {0: 4, 1: 5, 2: 6, 3: 7, 4: 0, 5: 1, 6: 2, 7: 3, 8: 8, 9: 9}


def _team(raw: dict, side: str) -> dict:
    return {
        "pos": [tuple(p) for p in raw[f"{side}_team"]],
        "dir": [tuple(d) for d in raw[f"{side}_team_direction"]],
        "tired": list(raw[f"{side}_team_tired_factor"]),
        "active": list(raw[f"{side}_team_active"]),
        "yellow": list(raw[f"{side}_team_yellow_card"]),
        "roles": list(raw[f"{side}_team_roles"]),
    }


def _own_frame(raw: dict, side: int) -> dict:
    """The raw observation seen by ``side``, turned by hand: everything a reference needs, in plain Python."""
    names = ("left", "right") if side == 0 else ("right", "left")
    own, opp = _team(raw, names[0]), _team(raw, names[1])
    ball, ball_dir = list(raw["ball"]), list(raw["ball_direction"])
    sticky = [list(s) for s in raw[f"{names[0]}_agent_sticky_actions"]]
    if side == 1:
        for team in (own, opp):
            team["pos"] = [(-x, -y) for x, y in team["pos"]]
            team["dir"] = [(-x, -y) for x, y in team["dir"]]
        ball = [-ball[0], -ball[1], ball[2]]
        ball_dir = [-ball_dir[0], -ball_dir[1], ball_dir[2]]
        sticky = [[s[MIRRORED_DIRECTION[i]] for i in range(10)] for s in sticky]
    owned = raw["ball_owned_team"]
    owner = "none" if owned == -1 else ("own" if owned == side else "opp")
    return {"own": own, "opp": opp, "ball": ball, "ball_dir": ball_dir, "ball_rot": list(raw["ball_rotation"]),
            "owner": owner, "owner_player": raw["ball_owned_player"],
            "controlled": list(raw[f"{names[0]}_agent_controlled_player"]), "sticky": sticky,
            "score_own": raw["score"][side], "score_opp": raw["score"][1 - side],
            "steps_left": raw["steps_left"], "game_mode": raw["game_mode"]}


def _block(pos, direction, tired, me) -> list[float]:
    x, y = pos
    dx, dy = direction
    rx, ry = x - me[0], y - me[1]
    return [x, y / 0.42, rx / 2, ry / 0.84, dx * 50, dy * 50, math.hypot(dx * 50, dy * 50),
            math.hypot(rx, ry) / 2, tired]


def _clip(value: float) -> float:
    return max(-3.0, min(3.0, value))


def reference_mask(frame: dict, agent: int) -> list[int]:
    """The action-mask rules of docs/football.md, one by one."""
    me = frame["own"]["pos"][frame["controlled"][agent]]
    sticky = frame["sticky"][agent]
    owns = frame["owner"] == "own" and frame["owner_player"] == frame["controlled"][agent]
    near_loose_ball = frame["owner"] == "none" and math.dist(me, frame["ball"][:2]) < 0.03
    mask = [1] * 19
    for kick in (9, 10, 11, 12):  # long, high, short pass, shot
        mask[kick] = int(owns or near_loose_ball)
    mask[13] = int(not sticky[8])  # sprint
    mask[14] = int(any(sticky[:8]))  # release direction
    mask[15] = int(bool(sticky[8]))  # release sprint
    mask[16] = int(frame["owner"] != "own" and frame["game_mode"] == 0)  # sliding
    mask[17] = int(owns and not sticky[9])  # dribble
    mask[18] = int(bool(sticky[9]))  # release dribble
    return mask


def reference_features(raw: dict, side: int, agent: int) -> np.ndarray:
    """Table 4 for agent ``agent`` of ``side``, written element by element."""
    f = _own_frame(raw, side)
    own, opp = f["own"], f["opp"]
    n = len(own["pos"])
    c = f["controlled"][agent]
    me = own["pos"][c]
    bx, by, bz = f["ball"]
    dist_ball = lambda p: math.hypot(p[0] - bx, p[1] - by)  # noqa: E731
    owns = f["owner"] == "own" and f["owner_player"] == c
    out: list[float] = []
    # controlling player
    role = [0.0] * 10
    role[own["roles"][c]] = 1.0
    dx, dy = own["dir"][c]
    out += [me[0], me[1] / 0.42, dx * 50, dy * 50, math.hypot(dx * 50, dy * 50), *role, own["tired"][c],
            float(owns), dist_ball(me) / 2, math.hypot(me[0] - 1.0, me[1]) / 2]
    # ball
    vx, vy, vz = _clip(f["ball_dir"][0] * 10), _clip(f["ball_dir"][1] * 10), _clip(f["ball_dir"][2] * 2.5)
    owner = [float(f["owner"] == kind) for kind in ("none", "own", "opp")]
    in_box = float(bx >= 1 - 16.5 / 52.5 and abs(by) <= 20.16 * 0.42 / 34)
    out += [bx, by / 0.42, bz / 3, vx, vy, vz, math.hypot(vx, vy), *f["ball_rot"], (bx - me[0]) / 2,
            (by - me[1]) / 0.84, dist_ball(me) / 2, *owner, float(owns), in_box]
    # teammates, nearest teammate, opponents, nearest opponent
    mates = [_block(own["pos"][j], own["dir"][j], own["tired"][j], me) for j in range(n) if j != c]
    rivals = [_block(opp["pos"][j], opp["dir"][j], opp["tired"][j], me) for j in range(len(opp["pos"]))]
    out += [v for b in mates for v in b] + min(mates, key=lambda b: b[7])
    out += [v for b in rivals for v in b] + min(rivals, key=lambda b: b[7])
    out += [float(v) for v in reference_mask(f, agent)]
    # match state
    modes = [0.0] * 7
    modes[f["game_mode"]] = 1.0
    out += [f["steps_left"] / DURATION, min(f["score_own"], 10) / 10, min(f["score_opp"], 10) / 10, *modes]
    # offside: beyond the second-last opponent, the ball and the halfway line
    own_x, opp_x = sorted(p[0] for p in own["pos"]), sorted(p[0] for p in opp["pos"])
    own_line, opp_line = max(opp_x[-2], bx, 0.0), min(own_x[1], bx, 0.0)
    out += [float(p[0] > own_line) for p in own["pos"]] + [float(p[0] < opp_line) for p in opp["pos"]]
    # cards: yellow (own, opp), then sent off (own, opp)
    out += [float(v) for v in own["yellow"] + opp["yellow"]]
    out += [float(not v) for v in own["active"] + opp["active"]]
    out += [float(v) for v in f["sticky"][agent]]
    out += [dist_ball(own["pos"][j]) / 2 for j in range(n) if j != c] + [dist_ball(p) / 2 for p in opp["pos"]]
    third = 0 if me[0] < -1 / 3 else 1 if me[0] < 1 / 3 else 2
    channel = 0 if me[1] < -0.14 else 1 if me[1] < 0.14 else 2
    area = [0.0] * 6
    area[third] = area[3 + channel] = 1.0
    out += area
    if n >= 3:
        field = own["pos"][1:]
        pairs = [(a, b) for i, a in enumerate(field) for b in field[i + 1:]]
        out.append(sum(math.dist(a, b) for a, b in pairs) / len(pairs))
    return np.array(out)


def reference_state(raw: dict, side: int) -> np.ndarray:
    f = _own_frame(raw, side)
    out: list[float] = []
    for team in (f["own"], f["opp"]):
        for j in range(len(team["pos"])):
            x, y = team["pos"][j]
            dx, dy = team["dir"][j]
            out += [x, y / 0.42, dx * 50, dy * 50, team["tired"][j], float(team["active"][j]), float(team["yellow"][j])]
    bx, by, bz = f["ball"]
    out += [bx, by / 0.42, bz / 3, _clip(f["ball_dir"][0] * 10), _clip(f["ball_dir"][1] * 10),
            _clip(f["ball_dir"][2] * 2.5), *f["ball_rot"]]
    out += [float(f["owner"] == kind) for kind in ("none", "own", "opp")]
    modes = [0.0] * 7
    modes[f["game_mode"]] = 1.0
    out += [f["steps_left"] / DURATION, min(f["score_own"], 10) / 10, min(f["score_opp"], 10) / 10, *modes]
    return np.array(out)


def crafted(n: int, seed: int, **overrides) -> dict:
    """A raw observation with n players a side, every field set to something non-trivial."""
    rng = np.random.default_rng(seed)
    left = [(-0.98, 0.01)] + [(float(rng.uniform(-0.9, 0.9)), float(rng.uniform(-0.4, 0.4))) for _ in range(n - 1)]
    right = [(0.97, -0.02)] + [(float(rng.uniform(-0.9, 0.9)), float(rng.uniform(-0.4, 0.4))) for _ in range(n - 1)]
    sticky = [[int(v) for v in rng.random(10) < 0.3] for _ in range(n - 1)]
    raw = raw_observation(left, right, ball=(float(rng.uniform(-0.9, 0.9)), float(rng.uniform(-0.4, 0.4)), 0.4),
                          ball_direction=(0.05, -0.4, 0.3), score=(2, 11), steps_left=123, game_mode=3,
                          left_sticky=sticky, right_sticky=sticky[::-1])
    raw.update({
        "left_team_direction": rng.uniform(-0.02, 0.02, (n, 2)), "right_team_direction": rng.uniform(-0.02, 0.02, (n, 2)),
        "left_team_tired_factor": rng.uniform(0, 0.3, n), "right_team_tired_factor": rng.uniform(0, 0.3, n),
        "left_team_yellow_card": rng.random(n) < 0.5, "right_team_yellow_card": rng.random(n) < 0.5,
        "left_team_active": rng.random(n) < 0.7, "right_team_active": rng.random(n) < 0.7,
        "left_team_roles": np.array([0, 7, 9, 2, 1][:n]), "right_team_roles": np.array([0, 1, 2, 9, 7][:n]),
        "ball_rotation": np.array([0.1, -0.2, 0.3]),
    })
    raw.update(overrides)
    return raw


def _encode(raw: dict, side: int) -> tuple[np.ndarray, np.ndarray]:
    n = len(raw["left_team"])
    return FeatureEncoder(FeatureLayout(n, n), DURATION).encode(team_view(raw, side))


@pytest.mark.parametrize("n,dim", [(2, 142), (3, 169), (5, 221)], ids=["single", "two", "5v5"])
@pytest.mark.parametrize("side", [0, 1], ids=["left", "right"])
@pytest.mark.parametrize("owner", [(-1, -1), (0, 1), (1, 1)], ids=["loose", "left_owns", "right_owns"])
def test_features_equal_the_reference_encoder(n, dim, side, owner):
    for seed in range(3):
        raw = crafted(n, seed, ball_owned_team=owner[0], ball_owned_player=owner[1])
        features, masks = _encode(raw, side)
        assert features.shape == (n - 1, dim)
        for agent in range(n - 1):
            expected = reference_features(raw, side, agent)
            assert expected.shape == (dim,)
            np.testing.assert_allclose(features[agent], expected, atol=1e-6, err_msg=f"seed {seed} agent {agent}")
            assert masks[agent].tolist() == reference_mask(_own_frame(raw, side), agent)


@pytest.mark.parametrize("n,dim", [(2, 50), (3, 64), (5, 92)], ids=["single", "two", "5v5"])
@pytest.mark.parametrize("side", [0, 1], ids=["left", "right"])
def test_global_state_equals_the_reference(n, dim, side):
    raw = crafted(n, 7, ball_owned_team=1, ball_owned_player=2 if n > 2 else 1)
    encoder = FeatureEncoder(FeatureLayout(n, n), DURATION)
    state = encoder.state(team_view(raw, side))
    assert state.shape == (dim,) == (encoder.layout.state_dim,)
    np.testing.assert_allclose(state, reference_state(raw, side), atol=1e-6)


# A 5v5 situation whose every value below is worked out by hand.
LEFT5 = [(-1.0, 0.0), (0.5, 0.21), (0.1, -0.1), (-0.2, 0.0), (0.4, 0.3)]
RIGHT5 = [(1.0, 0.0), (0.6, 0.21), (0.3, 0.0), (0.45, -0.2), (-0.5, 0.1)]


def _hand_raw(left_sticky: list[list[int]] | None = None, **overrides) -> dict:
    raw = raw_observation(LEFT5, RIGHT5, ball=(0.5, 0.21, 0.3), ball_direction=(0.02, 0.01, 0.0),
                          owned_team=0, owned_player=1, score=(1, 0), steps_left=100, game_mode=0,
                          left_sticky=left_sticky)
    raw["left_team_direction"] = np.array([[0, 0], [0.006, -0.008], [0, 0], [0, 0], [0, 0]], dtype=float)
    raw["left_team_tired_factor"] = np.array([0, 0.25, 0, 0, 0], dtype=float)
    raw["right_team_yellow_card"] = np.array([0, 0, 1, 0, 0], dtype=bool)
    raw["left_team_active"] = np.array([1, 1, 1, 1, 0], dtype=bool)
    raw.update(overrides)
    return raw


def test_5v5_values_worked_out_by_hand():
    at = _offsets(5)
    assert at == {"controlling_player": 0, "ball": 19, "teammates": 37, "nearest_teammate": 73, "opponents": 82,
                  "nearest_opponent": 127, "available_actions": 136, "match_state": 155, "offside": 165,
                  "cards": 175, "sticky_actions": 195, "distance_to_ball": 205, "active_area": 214, "team_spacing": 220}
    features, _ = _encode(_hand_raw(), 0)
    me = features[0]  # the agent on player 1 at (0.5, 0.21), on the ball
    cp = at["controlling_player"]
    assert me[cp:cp + 5] == pytest.approx([0.5, 0.5, 0.3, -0.4, 0.5])  # (0.006, -0.008) * 50: a 3-4-5 triangle
    assert me[cp + 5:cp + 15].tolist() == [0] * 9 + [1]  # role 9, the centre forward
    assert me[cp + 15:cp + 19] == pytest.approx([0.25, 1.0, 0.0, math.hypot(0.5, 0.21) / 2])
    b = at["ball"]
    assert me[b:b + 7] == pytest.approx([0.5, 0.5, 0.1, 0.2, 0.1, 0.0, math.hypot(0.2, 0.1)])
    assert me[b + 13:b + 18].tolist() == [0, 1, 0, 1, 0]  # own team owns it, this agent does; (0.5, 0.21) is outside the box
    # The nearest teammate of player 1 is player 4 at (0.4, 0.3): 0.1346 away; the nearest opponent player 1 at (0.6, 0.21).
    nt = at["nearest_teammate"]
    assert me[nt:nt + 4] == pytest.approx([0.4, 0.3 / 0.42, -0.05, 0.09 / 0.84])
    assert me[nt + 7] == pytest.approx(math.hypot(0.1, 0.09) / 2)
    no = at["nearest_opponent"]
    assert me[no:no + 4] == pytest.approx([0.6, 0.5, 0.05, 0.0]) and me[no + 7] == pytest.approx(0.05)
    ms = at["match_state"]
    assert me[ms:ms + 4] == pytest.approx([0.25, 0.1, 0.0, 1.0])
    # Offside: the opponents' second-last player is at x = 0.6, the ball at 0.5: nobody of ours is beyond 0.6.
    # Theirs: our second-last player stands at x = -0.2, so their player at -0.5 is offside.
    assert me[at["offside"]:at["offside"] + 10].tolist() == [0, 0, 0, 0, 0, 0, 0, 0, 0, 1]
    cards = me[at["cards"]:at["cards"] + 20].tolist()
    assert cards == [0] * 7 + [1] + [0] * 6 + [1] + [0] * 5  # their player 2 booked, our player 4 sent off
    # Distances to the ball (0.5, 0.21) of our players 0, 2, 3, 4, then of their five, halved.
    d = at["distance_to_ball"]
    expected = [math.hypot(1.5, 0.21), math.hypot(0.4, 0.31), math.hypot(0.7, 0.21), math.hypot(0.1, 0.09),
                math.hypot(0.5, 0.21), 0.1, math.hypot(0.2, 0.21), math.hypot(0.05, 0.41), math.hypot(1.0, 0.11)]
    assert me[d:d + 9] == pytest.approx([v / 2 for v in expected])
    aa = at["active_area"]
    assert me[aa:aa + 6].tolist() == [0, 0, 1, 0, 0, 1]  # front third (x = 0.5), right channel (y = 0.21)
    pairs = [math.dist(a, b) for i, a in enumerate(LEFT5[1:]) for b in LEFT5[i + 2:]]
    assert len(pairs) == 6 and me[at["team_spacing"]] == pytest.approx(sum(pairs) / 6)
    # The agent on player 3 at (-0.2, 0.0): middle third, centre channel, not on the ball.
    other = features[2]
    assert other[aa:aa + 6].tolist() == [0, 1, 0, 0, 1, 0]
    assert other[cp + 16] == 0 and other[b + 16] == 0 and other[b + 14] == 1


def test_right_team_sees_the_same_situation_turned_round():
    """The same 5v5 situation with the teams' roles swapped and the pitch turned by 180 degrees gives the right team the left team's features."""
    raw = _hand_raw(left_sticky=[[1, 0, 0, 0, 0, 0, 0, 0, 1, 0]] + [[0] * 10] * 3)
    turned = raw_observation([(-x, -y) for x, y in RIGHT5], [(-x, -y) for x, y in LEFT5], ball=(-0.5, -0.21, 0.3),
                             ball_direction=(-0.02, -0.01, 0.0), owned_team=1, owned_player=1, score=(0, 1),
                             steps_left=100, game_mode=0,
                             right_sticky=[[0, 0, 0, 0, 1, 0, 0, 0, 1, 0]] + [[0] * 10] * 3)  # "right" on screen is their "left"
    for key in ("team_direction", "team_tired_factor", "team_yellow_card", "team_active", "team_roles"):
        turned[f"right_{key}"], turned[f"left_{key}"] = raw[f"left_{key}"], raw[f"right_{key}"]
    turned["right_team_direction"] = -raw["left_team_direction"]
    turned["left_team_direction"] = -raw["right_team_direction"]
    left_features, left_masks = _encode(raw, 0)
    right_features, right_masks = _encode(turned, 1)
    np.testing.assert_allclose(right_features, left_features, atol=1e-6)
    assert np.array_equal(right_masks, left_masks)
    at = _offsets(5)
    # Holding "right" on screen is holding "left" (sticky bit 0) in the right team's own frame.
    assert right_features[0][at["sticky_actions"]:at["sticky_actions"] + 10].tolist() == [1, 0, 0, 0, 0, 0, 0, 0, 1, 0]
    assert right_features[0][0:2] == pytest.approx([0.5, 0.5])
    encoder = FeatureEncoder(FeatureLayout(5, 5), DURATION)
    np.testing.assert_allclose(encoder.state(team_view(turned, 1)), encoder.state(team_view(raw, 0)), atol=1e-6)


# ------------------------------------------------------------------ action masks
KICKS = {9, 10, 11, 12}


def _legal(raw: dict, agent: int = 0, side: int = 0) -> set[int]:
    _, masks = _encode(raw, side)
    return set(np.flatnonzero(masks[agent]).tolist())


def test_mask_on_the_ball_allows_kicks_and_dribble_but_not_sliding():
    legal = _legal(_hand_raw())
    assert legal == set(range(19)) - {14, 15, 16, 18}  # no direction or sprint held, nothing to release


def test_mask_without_the_ball_forbids_kicks_and_dribble_and_allows_sliding():
    raw = _hand_raw(ball_owned_team=1, ball_owned_player=1)
    assert _legal(raw) == set(range(19)) - KICKS - {14, 15, 17, 18}
    # A teammate on the ball: no kicks for this agent, no sliding for anyone of the team.
    raw = _hand_raw(ball_owned_team=0, ball_owned_player=4)
    assert _legal(raw) == set(range(19)) - KICKS - {14, 15, 16, 17, 18}


def test_mask_loose_ball_within_reach_allows_a_first_time_kick():
    near = _hand_raw(ball=np.array([0.52, 0.21, 0.1]), ball_owned_team=-1, ball_owned_player=-1)  # 0.02 away: within 0.03
    far = _hand_raw(ball=np.array([0.54, 0.21, 0.1]), ball_owned_team=-1, ball_owned_player=-1)  # 0.04 away
    assert KICKS <= _legal(near) and not KICKS & _legal(far)
    assert 17 not in _legal(near) and 16 in _legal(near)  # dribbling needs the ball itself


def test_mask_sliding_only_in_open_play():
    raw = _hand_raw(ball_owned_team=1, ball_owned_player=1, game_mode=5)  # their throw-in
    assert 16 not in _legal(raw)


def test_mask_toggles_follow_the_sticky_state():
    held = [[0, 0, 1, 0, 0, 0, 0, 0, 1, 1]] + [[0] * 10] * 3  # top, sprinting, dribbling
    legal = _legal(_hand_raw(left_sticky=held))
    assert {14, 15, 18} <= legal and not {13, 17} & legal
    assert set(range(9)) <= legal  # directions and idle are always legal


@pytest.mark.parametrize("position,third,channel", [
    ((-1.0 / 3.0, 0.0), 1, 1), ((1.0 / 3.0, 0.0), 2, 1), ((-0.34, 0.0), 0, 1),
    ((0.0, -0.42 / 3.0), 1, 1), ((0.0, 0.42 / 3.0), 1, 2), ((0.0, -0.15), 1, 0), ((1.02, 0.43), 2, 2),
])
def test_active_area_follows_the_boundary_rule(position, third, channel):
    """An inner boundary belongs to the third (channel) on its +x (+y) side, as in the reward terms and criteria."""
    raw = _hand_raw(left_team=np.array([LEFT5[0], position, *LEFT5[2:]]))
    area = _encode(raw, 0)[0][0][_offsets(5)["active_area"]:][:6]
    assert area.tolist() == [float(i == third) for i in range(3)] + [float(i == channel) for i in range(3)]


def test_the_one_agent_encoder_gives_the_vectorised_encoders_values_on_real_play():
    """Single-player teams take a plain-Python path (``_encode_one``); it must give exactly the numbers
    of the vectorised path, over real engine play with random legal actions (set pieces included)."""
    from envs.registry import parallel_env

    env = parallel_env("grf_single_player_v1")
    agent = env.possible_agents[0]
    rng = np.random.default_rng(0)
    observations, _ = env.reset(seed=0)
    encoder, compared = env._encoder, 0
    try:
        for step in range(600):
            legal = np.flatnonzero(observations[agent]["action_mask"])
            observations, _, terminations, _, _ = env.step({agent: int(rng.choice(legal))})
            view = env._views[0]  # team_0 plays on the left in the small scenarios
            one, one_mask = encoder._encode_one(view)
            many, many_mask = encoder._encode_many(view)
            np.testing.assert_array_equal(one, many, err_msg=f"step {step}")
            np.testing.assert_array_equal(one_mask, many_mask, err_msg=f"step {step}")
            assert one.dtype == many.dtype and one_mask.dtype == many_mask.dtype
            compared += 1
            if terminations[agent]:
                observations, _ = env.reset(seed=step)
    finally:
        env.close()
    assert compared == 600


@pytest.mark.parametrize("sticky", [[0] * 10, [1, 0, 0, 0, 0, 0, 0, 0, 1, 0], [0, 0, 0, 1, 0, 0, 0, 0, 0, 1]],
                         ids=["idle", "sprinting", "dribbling"])
@pytest.mark.parametrize("game_mode", [0, 3])
def test_the_one_agent_encoder_gives_the_vectorised_encoders_values_on_crafted_views(sticky, game_mode):
    for seed in range(3):
        for owned_team, owned_player in ((-1, -1), (0, 1), (1, 1), (0, 0)):
            raw = crafted(2, seed, ball_owned_team=owned_team, ball_owned_player=owned_player)
            raw["game_mode"] = game_mode
            raw["left_agent_sticky_actions"] = [np.array(sticky, dtype=np.uint8)]
            raw["right_agent_sticky_actions"] = [np.array(sticky, dtype=np.uint8)]
            encoder = FeatureEncoder(FeatureLayout(2, 2), DURATION)
            for side in (0, 1):
                view = team_view(raw, side)
                for got, expected in zip(encoder._encode_one(view), encoder._encode_many(view)):
                    np.testing.assert_array_equal(got, expected)
