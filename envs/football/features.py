"""Vector features, action masks and global state (paper appendix A.2, Table 4).

Everything is computed once per team with numpy, for all of the team's agents
at once, from a :class:`TeamView` (so from the team's own side of the pitch).

Normalisation: x is kept in [-1, 1] and y is divided by 0.42, so positions lie
in [-1, 1]; relative positions are halved in x and divided by 0.84 in y;
distances are halved; player displacements per step are multiplied by 50
(a sprint is then about 1); the ball's displacement per step is multiplied by
10 across the pitch and by 2.5 vertically (a shot is then about 1) and clipped
to [-3, 3], since a deflection can briefly move it much faster; the ball's
height is divided by 3.

Per-player block (9 values, used for teammates, opponents and the nearest
of each): position (2), position relative to the agent (2), displacement (2),
speed (1), distance to the agent (1), tiredness (1). Player slots keep the
engine's order, which the scenario fixes by role, so a slot's role is
implicit.

Episode memory (the ``episode_memory`` group, last, in the envs built with
``FootballScenario.memory_features``): what the team has done so far this
episode, the quantities the style criteria judge at its end and the scripted
teachers pace themselves by (:func:`envs.football.metrics.memory_values`).

Pass lanes (the ``pass_lanes`` group, after the memory, in the envs built with
``FootballScenario.pass_lane_features``): for each teammate, in the teammate
slots' order, how clear the line from the agent to it is (the nearest
opponent's distance from the segment, counting only opponents level with it,
capped at ``LANE_GAP_CAP`` and scaled to [0, 1]) and whether it is *open*:
``PASS_RANGE`` away and no opponent within ``LANE_CLEARANCE`` of the line, the
margins by which the 5v5 teacher picks whom to pass to
(:class:`envs.football.teacher.SquadSettings`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.football import pitch
from envs.football.engine import GAME_MODES, N_ACTIONS
from envs.football.team_view import OWNER_NONE, OWNER_OPP, OWNER_OWN, TeamView

N_ROLES = 10
PLAYER_BLOCK = 9
DIR_SCALE = 50.0
BALL_DIR_SCALE = np.array([10.0, 10.0, 2.5])
BALL_DIR_CLIP = 3.0
POS_SCALE = np.array([1.0, 1.0 / 0.42])
REL_SCALE = np.array([0.5, 1.0 / 0.84])
BALL_POS_SCALE = np.array([1.0, 1.0 / 0.42, 1.0 / 3.0])
# A loose ball this close can be struck first time (about 1.5 m).
KICK_REACH = 0.03

A_SHORT_PASS, A_LONG_PASS, A_HIGH_PASS, A_SHOT = 11, 9, 10, 12
A_SPRINT, A_RELEASE_DIRECTION, A_RELEASE_SPRINT = 13, 14, 15
A_SLIDING, A_DRIBBLE, A_RELEASE_DRIBBLE = 16, 17, 18
STICKY_SPRINT, STICKY_DRIBBLE = 8, 9

MEMORY = ("mean_x", "mean_y", "hold_share", "run_share", "dribble_share", "sprint_share", "on_ball",
          "on_ball_fine")
"""The ``episode_memory`` values, in order (:func:`envs.football.metrics.memory_values`)."""
ON_BALL_STEPS, ON_BALL_FINE_STEPS = 200.0, 20.0
PASS_RANGE = (0.08, 0.45)
"""A teammate is open at this distance from the agent (pitch units)..."""
LANE_CLEARANCE = 0.04
"""...with no opponent nearer than this to the line between them."""
TWO_PLAYER_PASS_RANGE, TWO_PLAYER_LANE_CLEARANCE = (0.06, 0.4), 0.03
"""The same margins for the two-player teacher (``TeamSettings``) and ``grf_two_player_v4``'s lanes."""
LANE_GAP_CAP = 0.2
"""The lane's gap is given up to this distance (then divided by it)."""
PASS_LANE_VALUES = 2  # per teammate: the lane's gap, open


@dataclass(frozen=True)
class FeatureLayout:
    """Where each group of Table 4 lies in the feature vector."""

    n_own: int  # players per team, goalkeeper included
    n_opp: int
    memory: bool = False  # the episode_memory group
    pass_lanes: bool = False  # the pass_lanes group, last
    pass_range: tuple[float, float] = PASS_RANGE  # a teammate is open this far away...
    lane_clearance: float = LANE_CLEARANCE  # ...with no opponent this near its lane

    @property
    def groups(self) -> tuple[tuple[str, int], ...]:
        players = self.n_own + self.n_opp
        return (
            ("controlling_player", 19),
            ("ball", 18),
            ("teammates", PLAYER_BLOCK * (self.n_own - 1)),
            ("nearest_teammate", PLAYER_BLOCK),
            ("opponents", PLAYER_BLOCK * self.n_opp),
            ("nearest_opponent", PLAYER_BLOCK),
            ("available_actions", N_ACTIONS),
            ("match_state", 3 + len(GAME_MODES)),
            ("offside", players),
            ("cards", 2 * players),
            ("sticky_actions", 10),
            ("distance_to_ball", players - 1),
            ("active_area", 6),
            ("team_spacing", 1 if self.n_own - 1 >= 2 else 0),
            ("episode_memory", len(MEMORY) if self.memory else 0),
            ("pass_lanes", PASS_LANE_VALUES * (self.n_own - 1) if self.pass_lanes else 0),
        )

    @property
    def dim(self) -> int:
        return sum(size for _, size in self.groups)

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, size in self.groups:
            out[name] = slice(start, start + size)
            start += size
        return out

    @property
    def state_dim(self) -> int:
        return 7 * (self.n_own + self.n_opp) + 9 + 3 + 3 + len(GAME_MODES)


_OWNER_SLOT = {OWNER_NONE: 0, OWNER_OWN: 1, OWNER_OPP: 2}
# The scales as Python floats, for the one-agent encoder (the same numbers the arrays hold).
_PX, _PY = POS_SCALE.tolist()
_RX, _RY = REL_SCALE.tolist()
_BX, _BY, _BZ = BALL_POS_SCALE.tolist()
_BDX, _BDY, _BDZ = BALL_DIR_SCALE.tolist()
_KICKS = (A_LONG_PASS, A_HIGH_PASS, A_SHORT_PASS, A_SHOT)


class FeatureEncoder:
    """Encodes a team's view into per-agent features and action masks."""

    def __init__(self, layout: FeatureLayout, game_duration: int) -> None:
        self.layout = layout
        self.game_duration = float(game_duration)
        self._slices = layout.slices()
        self._dim = layout.dim
        self._starts = {name: part.start for name, part in self._slices.items()}
        n = layout.n_own
        # others[c] = the teammates of player c, in order.
        self._others = np.array([[j for j in range(n) if j != c] for c in range(n)], dtype=np.int64)
        outfield = np.arange(1, n)
        pairs = [(a, b) for i, a in enumerate(outfield) for b in outfield[i + 1:]]
        self._pair_a = np.array([a for a, _ in pairs], dtype=np.int64)
        self._pair_b = np.array([b for _, b in pairs], dtype=np.int64)
        self._rows = [np.arange(k) for k in range(n + 1)]
        # Columns that are the same for every agent of a team, filled by one assignment in encode().
        ball, match = self._starts["ball"], self._starts["match_state"]
        self._common = np.r_[
            ball:ball + 10, ball + 13:ball + 16, ball + 17,
            match:match + 3 + len(GAME_MODES),
            self._slices["offside"], self._slices["cards"],
            self._starts["distance_to_ball"] + n - 1:self._slices["distance_to_ball"].stop,
        ]

    # ------------------------------------------------------------- pieces
    def _players(self, pos: np.ndarray, direction: np.ndarray, tired: np.ndarray, me: np.ndarray) -> np.ndarray:
        """(k, n, 9) per-player blocks of ``n`` players relative to ``k`` agents at ``me``."""
        k, n = me.shape[0], pos.shape[0]
        rel = pos[None, :, :] - me[:, None, :]
        scaled_dir = direction * DIR_SCALE
        out = np.empty((k, n, PLAYER_BLOCK))
        out[:, :, 0:2] = pos * POS_SCALE
        out[:, :, 2:4] = rel * REL_SCALE
        out[:, :, 4:6] = scaled_dir
        out[:, :, 6] = np.sqrt((scaled_dir ** 2).sum(-1))
        out[:, :, 7] = np.sqrt((rel ** 2).sum(-1)) * 0.5
        out[:, :, 8] = tired
        return out

    def spacing(self, view: TeamView) -> float:
        """Mean distance between the team's outfield players (0 with fewer than two)."""
        if len(self._pair_a) == 0:
            return 0.0
        delta = view.own_pos[self._pair_a] - view.own_pos[self._pair_b]
        return float(np.sqrt((delta ** 2).sum(-1)).sum()) / len(self._pair_a)

    def _offside(self, view: TeamView) -> list[float]:
        """1.0 for every player standing in an offside position (own team first)."""
        ball_x = float(view.ball[0])
        own_x, opp_x = view.own_pos[:, 0].tolist(), view.opp_pos[:, 0].tolist()
        # Own attackers go towards +x; the line is the opponents' second-last player.
        own_limit = max(sorted(opp_x)[-2] if len(opp_x) >= 2 else 1.0, ball_x, 0.0)
        opp_limit = min(sorted(own_x)[1] if len(own_x) >= 2 else -1.0, ball_x, 0.0)
        return [float(x > own_limit) for x in own_x] + [float(x < opp_limit) for x in opp_x]

    def action_mask(self, view: TeamView, owns: np.ndarray, ball_dist: np.ndarray) -> np.ndarray:
        """(k, 19) legal actions: kicks need the ball, sliding needs the opponent to have it, toggles need their state."""
        k = len(owns)
        sticky = view.sticky > 0
        mask = np.ones((k, N_ACTIONS), dtype=np.int8)
        can_kick = owns | ((view.owner == OWNER_NONE) & (ball_dist < KICK_REACH))
        mask[:, A_LONG_PASS] = mask[:, A_HIGH_PASS] = mask[:, A_SHORT_PASS] = mask[:, A_SHOT] = can_kick
        mask[:, A_SLIDING] = (view.owner != OWNER_OWN) and view.game_mode == 0
        mask[:, A_SPRINT] = ~sticky[:, STICKY_SPRINT]
        mask[:, A_RELEASE_SPRINT] = sticky[:, STICKY_SPRINT]
        mask[:, A_DRIBBLE] = owns & ~sticky[:, STICKY_DRIBBLE]
        mask[:, A_RELEASE_DRIBBLE] = sticky[:, STICKY_DRIBBLE]
        mask[:, A_RELEASE_DIRECTION] = sticky[:, :8].any(axis=1)
        return mask

    # ------------------------------------------------------------- encode
    def _ball_values(self, view: TeamView) -> list[float]:
        """The ball's scaled position (3), clipped displacement (3), speed across the pitch and rotation (3)."""
        bx, by, bz = view.ball.tolist()
        dx, dy, dz = view.ball_dir.tolist()
        dx = min(max(dx * _BDX, -BALL_DIR_CLIP), BALL_DIR_CLIP)
        dy = min(max(dy * _BDY, -BALL_DIR_CLIP), BALL_DIR_CLIP)
        dz = min(max(dz * _BDZ, -BALL_DIR_CLIP), BALL_DIR_CLIP)
        return [bx * _BX, by * _BY, bz * _BZ, dx, dy, dz, math.hypot(dx, dy), *view.ball_rot.tolist()]

    def _match_values(self, view: TeamView) -> list[float]:
        """Time left, both scores (capped at 10) and the game mode one-hot."""
        modes = [0.0] * len(GAME_MODES)
        modes[view.game_mode] = 1.0
        return [view.steps_left / self.game_duration, min(view.score_own, 10) / 10.0, min(view.score_opp, 10) / 10.0,
                *modes]

    @staticmethod
    def _owner_values(view: TeamView) -> list[float]:
        owner = [0.0, 0.0, 0.0]
        owner[_OWNER_SLOT[view.owner]] = 1.0
        return owner

    @staticmethod
    def _card_values(view: TeamView) -> list[float]:
        """Yellow cards, then sent off, own team first."""
        return [*view.own_yellow.tolist(), *view.opp_yellow.tolist(),
                *(~view.own_active).tolist(), *(~view.opp_active).tolist()]

    def _common_values(self, view: TeamView, opp_ball_dist: np.ndarray) -> list[float]:
        """The values of ``self._common``, in its order, as Python floats (cheaper than many small numpy writes)."""
        bx, by = view.ball[:2].tolist()
        return [
            *self._ball_values(view), *self._owner_values(view), float(pitch.in_penalty_area(bx, by)),
            *self._match_values(view),
            *self._offside(view),
            *self._card_values(view),
            *(opp_ball_dist * 0.5).tolist(),
        ]

    def encode(self, view: TeamView, memory: list[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Features (k, dim) float32 and action masks (k, 19) int8 for the team's k agents.

        ``memory``: the team's :func:`envs.football.metrics.memory_values`, which a layout with ``memory``
        needs (and no other takes).

        Written group by group into one preallocated array: this runs for every
        team at every step, so it avoids temporaries and concatenations, and the
        values shared by the team's agents go in with one assignment. A team of
        one agent (the single-player scenario) takes :meth:`_encode_one`, which
        gives the same values from plain Python floats: at that size numpy's
        per-call cost is most of the time.
        """
        if (memory is not None) != self.layout.memory:
            raise ValueError("this feature layout has an episode_memory group: give the team's memory_values"
                             if self.layout.memory else "this feature layout has no episode_memory group")
        features, mask = self._encode_one(view) if len(view.controlled) == 1 else self._encode_many(view)
        if memory is not None:
            features[:, self._slices["episode_memory"]] = memory
        if self.layout.pass_lanes:
            features[:, self._slices["pass_lanes"]] = self.pass_lanes(view)
        return features, mask

    def pass_lanes(self, view: TeamView) -> np.ndarray:
        """(k, 2 (n - 1)) for the team's k agents: per teammate (slot order), the lane's scaled gap, then open.

        The gap is the nearest opponent's distance from the segment agent-teammate among those whose foot of
        the perpendicular falls strictly inside it (so one behind the agent or past the teammate does not
        close the lane), ``LANE_GAP_CAP`` when there is none."""
        c = view.controlled
        me = view.own_pos[c].astype(np.float64)  # (k, 2)
        mates = view.own_pos[self._others[c]].astype(np.float64)  # (k, n-1, 2)
        lane = mates - me[:, None, :]
        length2 = (lane ** 2).sum(-1)
        safe = np.where(length2 > 0.0, length2, 1.0)
        to_opp = view.opp_pos[None, None, :, :] - me[:, None, None, :]  # (k, 1, m, 2)
        t = (to_opp * lane[:, :, None, :]).sum(-1) / safe[:, :, None]  # (k, n-1, m)
        foot = t[..., None] * lane[:, :, None, :]
        gap = np.sqrt(((to_opp - foot) ** 2).sum(-1))
        gap = np.where((t > 0.0) & (t < 1.0), gap, np.inf).min(axis=-1)  # (k, n-1)
        distance = np.sqrt(length2)
        (near, far), clearance = self.layout.pass_range, self.layout.lane_clearance
        open_ = (distance >= near) & (distance <= far) & (gap >= clearance)
        out = np.empty((len(c), mates.shape[1], PASS_LANE_VALUES))
        out[:, :, 0] = np.minimum(gap, LANE_GAP_CAP) / LANE_GAP_CAP
        out[:, :, 1] = open_
        return out.reshape(len(c), -1)

    def _encode_many(self, view: TeamView) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`encode` for any number of agents, vectorised over them."""
        c = view.controlled
        k = len(c)
        rows = self._rows[k]
        at = self._starts
        n_own = len(view.own_pos)
        out = np.zeros((k, self._dim), dtype=np.float32)
        me = view.own_pos[c]
        ball2 = view.ball[:2]
        positions = np.concatenate((view.own_pos, view.opp_pos))  # own players first
        ball_dist = np.sqrt(((positions - ball2) ** 2).sum(-1))
        own_ball_dist = ball_dist[:n_own]
        my_ball_dist = own_ball_dist[c]
        owns = (view.owner == OWNER_OWN) & (view.owner_player == c)
        out[:, self._common] = self._common_values(view, ball_dist[n_own:])

        # Own and opposing players in one pass: (k, n + m, 9), own first.
        blocks = self._players(positions, np.concatenate((view.own_dir, view.opp_dir)),
                               np.concatenate((view.own_tired, view.opp_tired)), me)
        mine = blocks[rows, c]  # the agent's own block: position, displacement, speed, tiredness

        o = at["controlling_player"]
        out[:, o:o + 2] = mine[:, 0:2]
        out[:, o + 2:o + 5] = mine[:, 4:7]
        out[rows, o + 5 + view.own_roles[c]] = 1.0
        out[:, o + 15] = mine[:, 8]
        out[:, o + 16] = owns
        out[:, o + 17] = my_ball_dist * 0.5
        out[:, o + 18] = np.sqrt((me[:, 0] - 1.0) ** 2 + me[:, 1] ** 2) * 0.5

        o = at["ball"]
        out[:, o + 10:o + 12] = (ball2 - me) * REL_SCALE
        out[:, o + 12] = my_ball_dist * 0.5
        out[:, o + 16] = owns

        own_blocks, opp_blocks = blocks[:, :n_own], blocks[:, n_own:]
        others = self._others[c]  # (k, n-1)
        mates = own_blocks[rows[:, None], others]
        out[:, self._slices["teammates"]] = mates.reshape(k, PLAYER_BLOCK * n_own - PLAYER_BLOCK)
        out[:, self._slices["nearest_teammate"]] = mates[rows, mates[:, :, 7].argmin(axis=1)]
        out[:, self._slices["opponents"]] = opp_blocks.reshape(k, PLAYER_BLOCK * len(view.opp_pos))
        out[:, self._slices["nearest_opponent"]] = opp_blocks[rows, opp_blocks[:, :, 7].argmin(axis=1)]

        mask = self.action_mask(view, owns, my_ball_dist)
        out[:, self._slices["available_actions"]] = mask
        out[:, self._slices["sticky_actions"]] = view.sticky
        o = at["distance_to_ball"]
        out[:, o:o + n_own - 1] = own_ball_dist[others] * 0.5
        o = at["active_area"]
        out[rows, o + pitch.third_index(me[:, 0])] = 1.0
        out[rows, o + 3 + pitch.channel_index(me[:, 1])] = 1.0
        if self.layout.n_own - 1 >= 2:
            out[:, at["team_spacing"]] = self.spacing(view)
        return out, mask

    def _encode_one(self, view: TeamView) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`encode` for a team with one agent, computed in the same order and precision."""
        me_index = int(view.controlled[0])
        own_pos, opp_pos = view.own_pos.tolist(), view.opp_pos.tolist()
        own_dir, opp_dir = view.own_dir.tolist(), view.opp_dir.tolist()
        own_tired, opp_tired = view.own_tired.tolist(), view.opp_tired.tolist()
        bx, by = view.ball[:2].tolist()
        mx, my = own_pos[me_index]
        sticky = view.sticky[0].tolist()
        owns = view.owner == OWNER_OWN and view.owner_player == me_index

        def block(pos, direction, tired):
            px, py = pos
            rx, ry = px - mx, py - my
            dx, dy = direction[0] * DIR_SCALE, direction[1] * DIR_SCALE
            return [px * _PX, py * _PY, rx * _RX, ry * _RY, dx, dy, math.sqrt(dx * dx + dy * dy),
                    math.sqrt(rx * rx + ry * ry) * 0.5, tired]

        def ball_distance(pos):
            dx, dy = pos[0] - bx, pos[1] - by
            return math.sqrt(dx * dx + dy * dy)

        own_ball = [ball_distance(pos) for pos in own_pos]
        opp_ball = [ball_distance(pos) for pos in opp_pos]
        my_ball = own_ball[me_index]
        others = [j for j in range(len(own_pos)) if j != me_index]
        mates = [block(own_pos[j], own_dir[j], own_tired[j]) for j in others]
        opponents = [block(opp_pos[j], opp_dir[j], opp_tired[j]) for j in range(len(opp_pos))]
        mine = block(own_pos[me_index], own_dir[me_index], own_tired[me_index])

        role = [0.0] * N_ROLES
        role[int(view.own_roles[me_index])] = 1.0

        mask = [1] * N_ACTIONS
        can_kick = int(owns or (view.owner == OWNER_NONE and my_ball < KICK_REACH))
        for action in _KICKS:
            mask[action] = can_kick
        sprinting, dribbling = sticky[STICKY_SPRINT] > 0, sticky[STICKY_DRIBBLE] > 0
        mask[A_SLIDING] = int(view.owner != OWNER_OWN and view.game_mode == 0)
        mask[A_SPRINT], mask[A_RELEASE_SPRINT] = int(not sprinting), int(sprinting)
        mask[A_DRIBBLE], mask[A_RELEASE_DRIBBLE] = int(owns and not dribbling), int(dribbling)
        mask[A_RELEASE_DIRECTION] = int(any(value > 0 for value in sticky[:8]))

        third, channel = [0.0] * 3, [0.0] * 3
        third[int(mx >= -pitch.THIRD_X) + int(mx >= pitch.THIRD_X)] = 1.0
        channel[int(my >= -pitch.CHANNEL_Y) + int(my >= pitch.CHANNEL_Y)] = 1.0

        values = [
            # controlling player
            mine[0], mine[1], mine[4], mine[5], mine[6], *role, mine[8], float(owns), my_ball * 0.5,
            math.sqrt((mx - 1.0) * (mx - 1.0) + my * my) * 0.5,
            # ball
            *self._ball_values(view),
            (bx - mx) * _RX, (by - my) * _RY, my_ball * 0.5, *self._owner_values(view), float(owns),
            float(pitch.in_penalty_area(bx, by)),
            *(value for mate in mates for value in mate),
            *(min(mates, key=lambda b: b[7]) if mates else []),
            *(value for opponent in opponents for value in opponent),
            *min(opponents, key=lambda b: b[7]),
            *mask,
            *self._match_values(view),
            *self._offside(view),
            *self._card_values(view),
            *sticky,
            *(own_ball[j] * 0.5 for j in others), *(distance * 0.5 for distance in opp_ball),
            *third, *channel,
        ]
        if self.layout.n_own - 1 >= 2:
            values.append(self.spacing(view))
        if self.layout.memory:
            values += [0.0] * len(MEMORY)  # filled by encode()
        if self.layout.pass_lanes:
            values += [0.0] * (PASS_LANE_VALUES * (len(own_pos) - 1))  # filled by encode()
        return np.array([values], dtype=np.float32), np.array([mask], dtype=np.int8)

    def state(self, view: TeamView) -> np.ndarray:
        """The global state from the team's side: every player, the ball, possession and the match.

        Per player (own team first): position (2), displacement (2), tiredness, active, yellow card; then
        the ball's position (3), its clipped displacement (3) and rotation (3), the owner one-hot and the
        match state. Built from Python floats, as for one agent's features: at these sizes numpy's
        per-call cost is most of the time.
        """
        values: list[float] = []
        for pos, direction, tired, active, yellow in (
                (view.own_pos, view.own_dir, view.own_tired, view.own_active, view.own_yellow),
                (view.opp_pos, view.opp_dir, view.opp_tired, view.opp_active, view.opp_yellow)):
            for (x, y), (dx, dy), t, a, c in zip(pos.tolist(), direction.tolist(), tired.tolist(), active.tolist(),
                                                 yellow.tolist()):
                values += (x * _PX, y * _PY, dx * DIR_SCALE, dy * DIR_SCALE, t, float(a), float(c))
        ball = self._ball_values(view)
        values += (*ball[:6], *ball[7:], *self._owner_values(view), *self._match_values(view))  # no ball speed here
        return np.array(values, dtype=np.float32)
