"""A scripted single-player footballer that follows every style parameter: a teacher for imitation.

:class:`StylePlayer` plays ``team_0``'s one outfield player of the
single-player scenario from the env's latest :class:`~envs.football.team_view.TeamView`
(which the policy does not see: it gets the Table 4 features) and its style:

* **Shot Type** (a shot style on): win the ball, carry it into the asked zone
  (the goal area, or the penalty area outside it), picking the point of the zone
  it reaches furthest ahead of the defender and steering clear of where the
  defender can get to, then face the goal and press shot for one step
  (gfootball kicks when the button is released); in the penalty area it
  shoots only from ``penalty_shot_x`` on, unless an opponent is about to
  reach it.
* **Area X / Area Y** with a Move Type: win the ball, carry it to the middle of
  the asked third and channel, and circle there; with no area asked in a group,
  the player keeps its coordinate in it.
* **Area X / Area Y** alone: nothing asks for the ball, so the player sprints to
  the area's middle without it and stands there.
* **Move Type**: with the ball it dribbles (the dribble toggle on) or runs (both
  toggles off) as asked, and sprints only within the 20% of moves that the
  criterion leaves to other kinds: for the last stretch into a shot zone, or the
  long way to an area.

Without the ball, when it needs it, it runs (sprinting when far) to where the
ball will be a few steps on, goal-side of an opposing carrier and then into it.
Every action it returns is legal under the env's action mask, so a toggle
(sprint, dribble) costs a step, as it costs the policy.
``lcmsp imitate --scenario grf-single-player`` copies it into the policy network
and ``--policy teacher`` measures it with the project's own evaluation
(docs/football.md, "The scripted footballer").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.football import pitch
from envs.football.features import (A_DRIBBLE, A_RELEASE_DIRECTION, A_RELEASE_DRIBBLE, A_RELEASE_SPRINT, A_SHOT,
                                     A_SPRINT, STICKY_DRIBBLE, STICKY_SPRINT)
from envs.football.team_view import OWNER_OPP, OWNER_OWN

IDLE = 0
# The eight direction actions by 45-degree sector, counter-clockwise from +x in the team's frame
# (+y is gfootball's "bottom"): right, bottom_right, bottom, bottom_left, left, top_left, top, top_right.
_DIRECTIONS = (5, 6, 7, 8, 1, 2, 3, 4)

_TOUCHLINE_Y = 0.42
AREA_X_TARGETS = {"front": 0.7, "middle": 0.0, "back": -0.66}
AREA_Y_TARGETS = {"left": -0.27, "centre": 0.0, "right": 0.27}


@dataclass
class PlayerSettings:
    """Distances in pitch units (x: 52.5 m per unit, y: 81 m per unit)."""

    goal_area_aims: tuple[tuple[float, float], ...] = ((0.92, -0.04), (0.92, 0.0), (0.92, 0.04))
    """Where the carrier may head for a goal-area shot (inside the goal area, x >= 0.895, |y| <= 0.113)."""
    penalty_area_aims: tuple[tuple[float, float], ...] = ((0.84, -0.07), (0.85, 0.0), (0.84, 0.07))
    """Where it may head for a penalty-area shot (outside the goal area, inside the box)."""
    zone_margin: float = 0.005
    """How far inside the asked zone the carrier must be to shoot..."""
    penalty_shot_x: float = 0.8
    """...and, in the penalty area, how far up (a shot from its edge rarely beats the keeper)..."""
    pressed_distance: float = 0.04
    """...unless an opponent is nearer than this: then it shoots from anywhere in the zone."""
    hold_radius: float = 0.04
    """Near the area's middle the carrier circles within this distance rather than stopping."""
    shot_release_steps: int = 3
    """Steps after pressing shot in which the player only faces the goal, while gfootball plays the kick."""
    lookahead_steps: float = 6.0
    """Steps ahead at which the carrier compares where each direction takes it."""
    carry_speed: float = 0.01
    """How far the carrier moves in a step (about 0.0095 running with the ball)."""
    defender_speed: float = 0.006
    """How much closer an opponent gets in a step, running at the carrier."""
    clearance: float = 0.05
    """The carrier keeps this far from where an opponent can be..."""
    clearance_weight: float = 1.5
    """...weighing each unit short of it as this many units of distance from the aim."""
    sprint_from: float = 0.06
    """Without the ball the player sprints while the ball is farther than this."""
    sprint_share: float = 0.15
    """At most this share of the carrier's moves are sprints (Move Type's criterion asks 80% of one kind)."""
    burst_distance: float = 0.3
    """The carrier sprints (within ``sprint_share``) when the aim in a shot zone is nearer than this."""
    area_burst_distance: float = 0.25
    """The carrier sprints (within ``sprint_share``) while the middle of the asked area is farther than this."""
    arrive_radius: float = 0.02
    """Without a move or shot style the player sprints to the area's middle and stands within this of it."""
    ball_lead_steps: float = 3.0
    """Steps of the ball's motion ahead that the player runs towards."""
    goal_side: float = 0.03
    """Against an opposing carrier the player runs to this far goal-side of the ball, then into it..."""
    engage_distance: float = 0.05
    """...or straight into it from nearer than this."""


def direction_action(dx: float, dy: float) -> int:
    """The direction action closest to the displacement (dx, dy) in the team's frame."""
    sector = int(round(math.atan2(dy, dx) / (math.pi / 4))) % 8
    return _DIRECTIONS[sector]


class StylePlayer:
    """The single-player teacher; see the module docstring. ``act(env)`` reads the env, ``reset()`` starts an episode."""

    team = "team_0"

    def __init__(self, settings: PlayerSettings | None = None) -> None:
        self.settings = settings or PlayerSettings()
        self._aim_index: int | None = None
        self._after_shot = 0

    def reset(self) -> None:
        self._aim_index = None
        self._after_shot = 0

    # ------------------------------------------------------------------ acting
    def act(self, env: Any) -> int:
        """The action for the env's current state (``env``: the PettingZoo env, or a wrapper with ``inner``)."""
        env = getattr(env, "inner", env)
        view = env.team_view(self.team)
        spec = env.spec
        values = env.style(f"{self.team}_player_0")
        style = {name: float(values[spec.index(name)]) for name in spec.names}
        sticky = view.sticky[0] > 0
        me = int(view.controlled[0])
        x, y = (float(v) for v in view.own_pos[me])
        owns = view.owner == OWNER_OWN and view.owner_player == me
        if self._after_shot > 0:
            # The shot button is released and the kick plays out: no other button meanwhile.
            self._after_shot -= 1
            return direction_action(1.0 - x, -y)
        asked = [name for name, value in style.items() if value >= 0.5]
        if not any(name.startswith(("shot_", "move_")) for name in asked):
            return self._go_to(self._area_target(style, x, y), x, y, sticky)  # the ball is not needed
        if not owns:
            return self._chase(view, x, y, sticky)
        return self._carry(view, style, x, y, sticky, env.team_stats(self.team).moves)

    @staticmethod
    def _area_target(style: dict[str, float], x: float, y: float) -> tuple[float, float]:
        """The middle of the asked third and channel; the player's own coordinate in a group with none asked."""
        tx = next((AREA_X_TARGETS[a] for a in pitch.AREA_X if style.get(f"area_x_{a}", 0.0) >= 0.5), x)
        ty = next((AREA_Y_TARGETS[a] for a in pitch.AREA_Y if style.get(f"area_y_{a}", 0.0) >= 0.5), y)
        return tx, ty

    def _go_to(self, target: tuple[float, float], x: float, y: float, sticky: np.ndarray) -> int:
        """Sprint to ``target`` and stand there."""
        dx, dy = target[0] - x, target[1] - y
        if math.hypot(dx, dy) > self.settings.arrive_radius:
            return A_SPRINT if not sticky[STICKY_SPRINT] else direction_action(dx, dy)
        if sticky[STICKY_SPRINT]:
            return A_RELEASE_SPRINT
        return A_RELEASE_DIRECTION if sticky[:8].any() else IDLE

    def _chase(self, view, x: float, y: float, sticky: np.ndarray) -> int:
        s = self.settings
        bx = float(view.ball[0] + s.ball_lead_steps * view.ball_dir[0])
        by = float(view.ball[1] + s.ball_lead_steps * view.ball_dir[1])
        if view.owner == OWNER_OPP:
            # Goal-side of the carrier: between it and our goal, so that it runs into us.
            gx, gy = -1.0 - bx, -by
            norm = math.hypot(gx, gy) or 1.0
            behind = (x - bx) * gx / norm + (y - by) * gy / norm  # how far goal-side of the ball we stand
            if behind < s.goal_side and math.hypot(bx - x, by - y) > s.engage_distance:
                bx, by = bx + s.goal_side * gx / norm, by + s.goal_side * gy / norm
        dx, dy = bx - x, by - y
        far = math.hypot(dx, dy) > s.sprint_from
        if far and not sticky[STICKY_SPRINT]:
            return A_SPRINT
        if not far and sticky[STICKY_SPRINT]:
            return A_RELEASE_SPRINT
        return direction_action(dx, dy)

    def _carry(self, view, style: dict[str, float], x: float, y: float, sticky: np.ndarray,
               moves: dict[str, int]) -> int:
        s = self.settings
        zone = next((z for z in ("goal_area", "penalty_area") if style.get(f"shot_{z}", 0.0) >= 0.5), None)
        if zone is not None:
            tx, ty = self._aim(view, zone, x, y)
        else:
            tx, ty = self._area_target(style, x, y)
        # The move kind first. A sprint is the third kind, so a carrier sprints only within the share that
        # Move Type leaves to other kinds.
        total, sprints = sum(moves.values()), moves.get("sprint", 0)
        # Hysteresis: a burst starts with room for a few sprinting steps and goes on while within the share.
        room = (sprints + 4 <= s.sprint_share * (total + 4)) if not sticky[STICKY_SPRINT] else (
            sprints + 1 <= (s.sprint_share + 0.03) * (total + 1))
        distance = math.hypot(tx - x, ty - y)
        # Into a shot zone, the last stretch; to an area, the long way there.
        burst = room and (distance < s.burst_distance if zone is not None else distance > s.area_burst_distance)
        if sticky[STICKY_SPRINT] and not burst:
            return A_RELEASE_SPRINT
        if burst and not sticky[STICKY_SPRINT]:
            return A_SPRINT
        dribble = style.get("move_dribble", 0.0) >= 0.5
        if dribble and not sticky[STICKY_DRIBBLE]:
            return A_DRIBBLE
        if not dribble and sticky[STICKY_DRIBBLE]:
            return A_RELEASE_DRIBBLE

        if zone is not None:
            if self._inside(zone, x, y) and (zone != "penalty_area" or x >= s.penalty_shot_x
                                             or self._nearest_opponent(view, x, y) < s.pressed_distance):
                # Face the goal, then press shot for one step: gfootball kicks on the button's release.
                at_goal = direction_action(1.0 - x, -y)
                if not sticky[at_goal - 1]:  # sticky bits 0-7 are direction actions 1-8
                    return at_goal
                self._after_shot = s.shot_release_steps
                return A_SHOT
            return self._towards(view, x, y, tx - x, ty - y)
        dx, dy = tx - x, ty - y
        r = math.hypot(dx, dy)
        if r < s.hold_radius:
            # Circle the middle of the area (counter-clockwise seen from above), so the carrier keeps moving
            # with the ball: along the tangent, pulled back toward the middle. A function of the position
            # alone, so that a policy which sees the position can copy it.
            ux, uy = (-dx / r, -dy / r) if r > 1e-6 else (1.0, 0.0)  # from the middle to the carrier
            dx, dy = -uy * s.hold_radius + dx * 0.5, ux * s.hold_radius + dy * 0.5
        return self._towards(view, x, y, dx, dy)

    def _towards(self, view, x: float, y: float, dx: float, dy: float) -> int:
        """Of the eight directions, the one whose position a few steps on is nearest the aim (dx, dy ahead)
        while keeping clear of where the opponents can get to by then."""
        s = self.settings
        tx, ty = x + dx, y + dy
        reach = s.lookahead_steps * s.carry_speed
        best, best_score = 0, -math.inf
        for sector, action in enumerate(_DIRECTIONS):
            a = sector * math.pi / 4
            step = min(reach, math.hypot(dx, dy))
            px, py = x + step * math.cos(a), y + step * math.sin(a)
            score = -math.hypot(tx - px, ty - py)
            for index, (ox, oy) in enumerate(view.opp_pos):
                if index == 0 and tx < pitch.PENALTY_AREA_X:
                    continue  # the goalkeeper stays home unless the carrier heads for the box
                # Where the opponent gets to in the same steps, running at the carrier's new position.
                gap = math.hypot(px - float(ox), py - float(oy))
                gap_after = max(gap - s.lookahead_steps * s.defender_speed, 0.0)
                score -= s.clearance_weight * max(s.clearance - gap_after, 0.0)
            if abs(py) > _TOUCHLINE_Y - 0.02 or px > 1.0 - 0.01 or px < -1.0 + 0.01:
                score -= 1.0  # off the pitch
            if score > best_score:
                best, best_score = action, score
        return best

    def _aim(self, view, zone: str, x: float, y: float) -> tuple[float, float]:
        """The point of the zone that the carrier reaches furthest ahead of the nearest outfield opponent,
        kept unless another is clearly better (so the carrier does not dither between two)."""
        s = self.settings
        points = s.goal_area_aims if zone == "goal_area" else s.penalty_area_aims
        opponents = view.opp_pos[1:]

        def lead(point: tuple[float, float]) -> float:
            mine = math.hypot(point[0] - x, point[1] - y)
            theirs = min((math.hypot(point[0] - float(ox), point[1] - float(oy)) for ox, oy in opponents),
                         default=math.inf)
            return theirs - mine

        leads = [lead(p) for p in points]
        best = int(np.argmax(leads))
        if self._aim_index is None or self._aim_index >= len(points) or leads[best] > leads[self._aim_index] + 0.05:
            self._aim_index = best
        return points[self._aim_index]

    @staticmethod
    def _nearest_opponent(view, x: float, y: float) -> float:
        return min((math.hypot(x - float(ox), y - float(oy)) for ox, oy in view.opp_pos), default=math.inf)

    def _inside(self, zone: str, x: float, y: float) -> bool:
        m = self.settings.zone_margin
        if zone == "goal_area":
            return x >= pitch.GOAL_AREA_X + m and abs(y) <= pitch.GOAL_AREA_HALF_WIDTH - m
        in_box = x >= pitch.PENALTY_AREA_X + m and abs(y) <= pitch.PENALTY_AREA_HALF_WIDTH - m
        return in_box and not pitch.in_goal_area(x + m, y)
