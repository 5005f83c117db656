"""A raw gfootball observation seen from one team's side of the pitch.

gfootball reports everything in the left team's frame: x in [-1, 1] towards
the right goal, y in [-0.42, 0.42] downwards. A team attacking right-to-left
sees the pitch rotated by 180 degrees (x and y negated, left and right teams
swapped, directional sticky bits mirrored), so every team plays left-to-right
in its own view and one policy serves both sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.football.engine import MIRROR_STICKY, RawObservation

OWNER_NONE, OWNER_OWN, OWNER_OPP = -1, 0, 1


@dataclass
class TeamView:
    """One team's view; player arrays are in the engine's player order (index 0 is the goalkeeper)."""

    own_pos: np.ndarray  # (n, 2)
    own_dir: np.ndarray  # (n, 2) displacement per step
    own_tired: np.ndarray  # (n,)
    own_active: np.ndarray  # (n,) False once sent off
    own_yellow: np.ndarray  # (n,)
    own_roles: np.ndarray  # (n,) gfootball role ids 0-9
    opp_pos: np.ndarray
    opp_dir: np.ndarray
    opp_tired: np.ndarray
    opp_active: np.ndarray
    opp_yellow: np.ndarray
    opp_roles: np.ndarray
    ball: np.ndarray  # (3,)
    ball_dir: np.ndarray  # (3,)
    ball_rot: np.ndarray  # (3,)
    owner: int  # OWNER_NONE / OWNER_OWN / OWNER_OPP
    owner_player: int  # index in the owning team, -1 when nobody owns the ball
    controlled: np.ndarray  # (k,) own player index controlled by each agent of the team
    sticky: np.ndarray  # (k, 10) sticky bits of each agent, in this team's frame
    score_own: int
    score_opp: int
    steps_left: int
    game_mode: int


def _keys(team: str) -> tuple[str, ...]:
    return tuple(f"{team}_{name}" for name in (
        "team", "team_direction", "team_tired_factor", "team_active", "team_yellow_card", "team_roles",
        "agent_sticky_actions", "agent_controlled_player"))


_SIDE_KEYS = ((_keys("left"), _keys("right")), (_keys("right"), _keys("left")))
_FLIP2 = np.array([-1.0, -1.0])
_FLIP3 = np.array([-1.0, -1.0, 1.0])


def _player_arrays(raw: RawObservation, keys: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """One team's tiredness, active flags, yellow cards and roles, in the dtypes a view holds."""
    return (np.asarray(raw[keys[2]], dtype=np.float64), np.asarray(raw[keys[3]], dtype=bool),
            np.asarray(raw[keys[4]], dtype=np.float64), np.asarray(raw[keys[5]], dtype=np.int64))


def team_view(raw: RawObservation, side: int) -> TeamView:
    """The view of the team on ``side`` (0 = left, 1 = right).

    The left team's view shares the raw observation's arrays (gfootball builds
    fresh ones every step); nothing downstream writes to a view.
    """
    own, opp = _SIDE_KEYS[side]
    owned = int(raw["ball_owned_team"])
    if owned == -1:
        owner = OWNER_NONE
    else:
        owner = OWNER_OWN if owned == side else OWNER_OPP
    sticky = np.asarray(raw[own[6]], dtype=np.float32).reshape(-1, len(MIRROR_STICKY))
    own_pos, own_dir, opp_pos, opp_dir = raw[own[0]], raw[own[1]], raw[opp[0]], raw[opp[1]]
    ball, ball_dir = raw["ball"], raw["ball_direction"]
    if side == 1:
        sticky = sticky[:, MIRROR_STICKY]
        own_pos, own_dir, opp_pos, opp_dir = own_pos * _FLIP2, own_dir * _FLIP2, opp_pos * _FLIP2, opp_dir * _FLIP2
        ball, ball_dir = ball * _FLIP3, ball_dir * _FLIP3
    score = raw["score"]
    own_tired, own_active, own_yellow, own_roles = _player_arrays(raw, own)
    opp_tired, opp_active, opp_yellow, opp_roles = _player_arrays(raw, opp)
    return TeamView(
        own_pos=own_pos, own_dir=own_dir, own_tired=own_tired, own_active=own_active, own_yellow=own_yellow,
        own_roles=own_roles,
        opp_pos=opp_pos, opp_dir=opp_dir, opp_tired=opp_tired, opp_active=opp_active, opp_yellow=opp_yellow,
        opp_roles=opp_roles,
        ball=ball,
        ball_dir=ball_dir,
        ball_rot=np.asarray(raw["ball_rotation"], dtype=np.float64),
        owner=owner,
        owner_player=int(raw["ball_owned_player"]) if owner != OWNER_NONE else -1,
        controlled=np.asarray(raw[own[7]], dtype=np.int64),
        sticky=sticky,
        score_own=int(score[side]),
        score_opp=int(score[1 - side]),
        steps_left=int(raw["steps_left"]),
        game_mode=int(raw["game_mode"]),
    )
