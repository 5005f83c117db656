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


def team_view(raw: RawObservation, side: int) -> TeamView:
    """The view of the team on ``side`` (0 = left, 1 = right)."""
    own, opp = ("left", "right") if side == 0 else ("right", "left")
    sign = 1.0 if side == 0 else -1.0
    owned = int(raw["ball_owned_team"])
    if owned == -1:
        owner = OWNER_NONE
    else:
        owner = OWNER_OWN if owned == side else OWNER_OPP
    sticky = np.asarray(raw[f"{own}_agent_sticky_actions"], dtype=np.float32).reshape(-1, len(MIRROR_STICKY))
    if side == 1:
        sticky = sticky[:, MIRROR_STICKY]
    flip2 = np.array([sign, sign])
    flip3 = np.array([sign, sign, 1.0])
    score = raw["score"]
    return TeamView(
        own_pos=raw[f"{own}_team"] * flip2,
        own_dir=raw[f"{own}_team_direction"] * flip2,
        own_tired=np.asarray(raw[f"{own}_team_tired_factor"], dtype=np.float64),
        own_active=np.asarray(raw[f"{own}_team_active"], dtype=bool),
        own_yellow=np.asarray(raw[f"{own}_team_yellow_card"], dtype=np.float64),
        own_roles=np.asarray(raw[f"{own}_team_roles"], dtype=np.int64),
        opp_pos=raw[f"{opp}_team"] * flip2,
        opp_dir=raw[f"{opp}_team_direction"] * flip2,
        opp_tired=np.asarray(raw[f"{opp}_team_tired_factor"], dtype=np.float64),
        opp_active=np.asarray(raw[f"{opp}_team_active"], dtype=bool),
        opp_yellow=np.asarray(raw[f"{opp}_team_yellow_card"], dtype=np.float64),
        opp_roles=np.asarray(raw[f"{opp}_team_roles"], dtype=np.int64),
        ball=raw["ball"] * flip3,
        ball_dir=raw["ball_direction"] * flip3,
        ball_rot=np.asarray(raw["ball_rotation"], dtype=np.float64),
        owner=owner,
        owner_player=int(raw["ball_owned_player"]) if owner != OWNER_NONE else -1,
        controlled=np.asarray(raw[f"{own}_agent_controlled_player"], dtype=np.int64),
        sticky=sticky,
        score_own=int(score[side]),
        score_opp=int(score[1 - side]),
        steps_left=int(raw["steps_left"]),
        game_mode=int(raw["game_mode"]),
    )
