"""Scripted footballers that follow every style parameter: teachers for imitation.

:class:`TeamStylePlayer` plays the two outfield players of the two-player drill with the same carrier
rules plus formation, passing and support, and :class:`SquadStylePlayer` (at the end) a 5v5 team's four,
each style Float moving its margins in proportion (:class:`SquadTeacher`: every team of the env); the rest
of this docstring is the single player's.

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
* **A Shot Type beside an area**: both criteria judge the whole episode, so the
  carrier keeps to the area and attacks the zone only once the attack leaves the
  episode's mean position inside it (``StylePlayer._paced``).
* **Area X / Area Y** alone: nothing asks for the ball, so the player sprints to
  the area's middle without it and stands there.
* **Move Type**: with the ball it dribbles (the dribble toggle on) or runs (both
  toggles off) as asked, and sprints only within the 20% of moves that the
  criterion leaves to other kinds: for the last stretch into a shot zone, or the
  long way to an area. With no Move Type asked it sprints in up to
  ``free_sprint_share`` of its moves, so that no kind's criterion is met unasked.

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
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from envs.football import pitch
from envs.football.features import (A_DRIBBLE, A_RELEASE_DIRECTION, A_RELEASE_DRIBBLE, A_RELEASE_SPRINT, A_SHORT_PASS,
                                     A_SHOT, A_SPRINT, LANE_CLEARANCE, PASS_RANGE, STICKY_DRIBBLE, STICKY_SPRINT,
                                     TWO_PLAYER_LANE_CLEARANCE, TWO_PLAYER_PASS_RANGE)
from envs.football.team_view import OWNER_NONE, OWNER_OPP, OWNER_OWN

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
    free_sprint_share: float | None = 0.4
    """With no Move Type asked, the carrier sprints whenever under this share of its moves are sprints (so that
    no kind holds the 80% that a Move Type's criterion asks); None: as with a Move Type."""
    attack_speed: float = 0.007
    """How far an attack on a shot zone is taken to move the carrier a step, for pacing it (see ``_paced``)..."""
    attack_slack: float = 1.5
    """...with this many times the straight line's steps..."""
    area_margin: float = 0.03
    """...and the episode's mean position kept this far inside each asked area."""
    wait_x: float = 0.45
    """Where along the pitch the carrier waits to attack when an Area Y and a Shot Type are asked (no Area X)."""
    arrive_radius: float = 0.02
    """Without a move or shot style the player sprints to the area's middle and stands within this of it."""
    ball_lead_steps: float = 3.0
    """Steps of the ball's motion ahead that the player runs towards."""
    goal_side: float = 0.03
    """Against an opposing carrier the player runs to this far goal-side of the ball, then into it..."""
    engage_distance: float = 0.05
    """...or straight into it from nearer than this."""


def _asked_zone(style: dict[str, float]) -> str | None:
    """The shot zone a style asks for (``goal_area`` / ``penalty_area``), or None."""
    return next((z for z in ("goal_area", "penalty_area") if style.get(f"shot_{z}", 0.0) >= 0.5), None)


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
        stats = env.team_stats(self.team)
        paced, wait = self._paced(style, stats, env.scenario.game_duration, x, y)
        return self._carry(view, paced, x, y, sticky, stats.moves, wait)

    def _paced(self, style: dict[str, float], stats, duration: int, x: float, y: float,
               mates: Sequence[tuple[float, float]] = ()) -> tuple[dict[str, float], tuple[float | None, float | None]]:
        """The style the carry follows when a Shot Type and an area are asked together.

        Both criteria judge the episode: the goal from the zone, and the mean position over every step played
        (a goal ends the episode). The carrier keeps to the asked area and carries the ball into the zone
        only once the episode's mean, with the attack's steps added (from here to the aim at ``attack_speed``,
        ``attack_slack`` times the straight line), stays ``area_margin`` inside every asked area; until then
        it holds the ball in the area, at ``wait_x`` along the pitch when no Area X is asked, on the pitch's
        middle line when no Area Y is. The mean is the outfield's: ``mates``, the carrier's outfield teammates,
        are taken to stay where they are. Returns the style to carry by and where to wait on an axis whose area
        is not asked (None: where the carrier is); either style alone is returned as given."""
        zone = _asked_zone(style)
        areas = {axis: next((a for a in names if style.get(f"area_{axis}_{a}", 0.0) >= 0.5), None)
                 for axis, names in (("x", pitch.AREA_X), ("y", pitch.AREA_Y))}
        if zone is None or not any(areas.values()):
            return style, (None, None)
        s = self.settings
        aims = s.goal_area_aims if zone == "goal_area" else s.penalty_area_aims
        ax, ay = aims[len(aims) // 2]
        n = s.attack_slack * math.hypot(ax - x, ay - y) / s.attack_speed
        steps, outfield = stats.steps + n, 1 + len(mates)
        # The outfield's mean over the attack's steps: the carrier's straight line beside its teammates.
        during = (((x + ax) / 2 + sum(p[0] for p in mates)) / outfield,
                  ((y + ay) / 2 + sum(p[1] for p in mates)) / outfield)
        mean = {"x": (stats.sum_x + n * during[0]) / steps, "y": (stats.sum_y + n * during[1]) / steps}
        area_of = {"x": pitch.area_x, "y": pitch.area_y}
        keeps = all(area is None or area_of[axis](mean[axis] - s.area_margin) == area
                    == area_of[axis](mean[axis] + s.area_margin) for axis, area in areas.items())
        if keeps and stats.steps + n <= duration:
            return {name: v for name, v in style.items() if not name.startswith("area_")}, (None, None)
        held = {name: v for name, v in style.items() if not name.startswith("shot_")}
        return held, (s.wait_x if areas["x"] is None else None, 0.0 if areas["y"] is None else None)

    @staticmethod
    def _area_target(style: dict[str, float], x: float, y: float,
                     default: tuple[float | None, float | None] = (None, None)) -> tuple[float, float]:
        """The middle of the asked third and channel; in a group with none asked, ``default``'s coordinate, or
        (None) the player's own."""
        dx, dy = (x if default[0] is None else default[0]), (y if default[1] is None else default[1])
        tx = next((AREA_X_TARGETS[a] for a in pitch.AREA_X if style.get(f"area_x_{a}", 0.0) >= 0.5), dx)
        ty = next((AREA_Y_TARGETS[a] for a in pitch.AREA_Y if style.get(f"area_y_{a}", 0.0) >= 0.5), dy)
        return tx, ty

    def _go_to(self, target: tuple[float, float], x: float, y: float, sticky: np.ndarray) -> int:
        """Sprint to ``target`` and stand there."""
        dx, dy = target[0] - x, target[1] - y
        if math.hypot(dx, dy) > self.settings.arrive_radius:
            return A_SPRINT if not sticky[STICKY_SPRINT] else direction_action(dx, dy)
        if sticky[STICKY_SPRINT]:
            return A_RELEASE_SPRINT
        return A_RELEASE_DIRECTION if sticky[:8].any() else IDLE

    def _ball_ahead(self, view) -> tuple[float, float]:
        """Where the ball will be ``ball_lead_steps`` steps on."""
        s = self.settings
        return (float(view.ball[0] + s.ball_lead_steps * view.ball_dir[0]),
                float(view.ball[1] + s.ball_lead_steps * view.ball_dir[1]))

    def _run_at(self, bx: float, by: float, x: float, y: float, sticky: np.ndarray) -> int:
        """Straight at (bx, by), sprinting while farther than ``sprint_from`` (the toggle first)."""
        far = math.hypot(bx - x, by - y) > self.settings.sprint_from
        if far != bool(sticky[STICKY_SPRINT]):
            return A_SPRINT if far else A_RELEASE_SPRINT
        return direction_action(bx - x, by - y)

    def _chase(self, view, x: float, y: float, sticky: np.ndarray) -> int:
        s = self.settings
        bx, by = self._ball_ahead(view)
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
               moves: dict[str, int], wait: tuple[float | None, float | None] = (None, None),
               clearance: tuple[float, float] | None = None) -> int:
        """The carrier's action: ``wait`` as for :meth:`_area_target`, ``clearance`` (distance, weight) in place
        of the settings' ``clearance`` and ``clearance_weight``."""
        s = self.settings
        zone = _asked_zone(style)
        if zone is not None:
            tx, ty = self._aim(view, zone, x, y)
        else:
            tx, ty = self._area_target(style, x, y, wait)
        # The move kind first. A sprint is the third kind, so a carrier sprints only within the share that
        # Move Type leaves to other kinds.
        total, sprints = sum(moves.values()), moves.get("sprint", 0)
        free = s.free_sprint_share is not None and not any(
            style.get(f"move_{kind}", 0.0) >= 0.5 for kind in ("run", "dribble", "sprint"))
        share = s.free_sprint_share if free else s.sprint_share
        # Hysteresis: a burst starts with room for a few sprinting steps and goes on while within the share.
        room = (sprints + 4 <= share * (total + 4)) if not sticky[STICKY_SPRINT] else (
            sprints + 1 <= (share + 0.03) * (total + 1))
        distance = math.hypot(tx - x, ty - y)
        # Into a shot zone, the last stretch; to an area, the long way there; with no Move Type, whenever.
        burst = room and (free or (distance < s.burst_distance if zone is not None else distance > s.area_burst_distance))
        if style.get("move_sprint", 0.0) >= 0.5:
            burst = True  # 5v5's third Move Type: carry the ball at a sprint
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
                return self._shoot(x, y, sticky)
            return self._towards(view, x, y, tx - x, ty - y, clearance)
        dx, dy = tx - x, ty - y
        r = math.hypot(dx, dy)
        if r < s.hold_radius:
            # Circle the middle of the area (counter-clockwise seen from above), so the carrier keeps moving
            # with the ball: along the tangent, pulled back toward the middle. A function of the position
            # alone, so that a policy which sees the position can copy it.
            ux, uy = (-dx / r, -dy / r) if r > 1e-6 else (1.0, 0.0)  # from the middle to the carrier
            dx, dy = -uy * s.hold_radius + dx * 0.5, ux * s.hold_radius + dy * 0.5
        return self._towards(view, x, y, dx, dy, clearance)

    def _shoot(self, x: float, y: float, sticky: np.ndarray) -> int:
        """Face the goal, then press shot for one step: gfootball kicks on the button's release."""
        at_goal = direction_action(1.0 - x, -y)
        if not sticky[at_goal - 1]:  # sticky bits 0-7 are direction actions 1-8
            return at_goal
        self._after_shot = self.settings.shot_release_steps
        return A_SHOT

    def _towards(self, view, x: float, y: float, dx: float, dy: float,
                 clearance: tuple[float, float] | None = None) -> int:
        """Of the eight directions, the one whose position a few steps on is nearest the aim (dx, dy ahead)
        while keeping clear of where the opponents can get to by then."""
        s = self.settings
        keep, weight = clearance or (s.clearance, s.clearance_weight)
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
                score -= weight * max(keep - gap_after, 0.0)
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


# --------------------------------------------------------------------------- two-player
FORMATION_TARGETS = {"formation_retreat": -0.66, "formation_balanced": 0.0, "formation_press": 0.6}
"""Where the team heads along the pitch for each Formation Type (the criterion: the outfield mean x in its third)."""
_FORMATION_AREAS = {"formation_retreat": "area_x_back", "formation_balanced": "area_x_middle",
                    "formation_press": "area_x_front"}


def _read_team(env: Any, team: str, players: list[StylePlayer], settings: PlayerSettings | None):
    """What a team teacher reads each step: the team's view, its style by name, each of our agents' position and
    sticky bits, and which of them has the ball (None: none); ``players`` grows to one per agent."""
    view = env.team_view(team)
    spec = env.spec
    values = env.style(f"{team}_player_0")
    style = {name: float(values[spec.index(name)]) for name in spec.names}
    n = len(view.controlled)
    while len(players) < n:
        players.append(StylePlayer(settings))
    me = [int(c) for c in view.controlled]
    pos = [(float(view.own_pos[m][0]), float(view.own_pos[m][1])) for m in me]
    sticky = [view.sticky[k] > 0 for k in range(n)]
    carrier = next((k for k in range(n) if view.owner == OWNER_OWN and view.owner_player == me[k]), None)
    return view, style, pos, sticky, carrier


def _lane_clear(view, x: float, y: float, mx: float, my: float, clearance: float) -> bool:
    """No opponent within ``clearance`` of the segment from (x, y) to (mx, my)."""
    vx, vy = mx - x, my - y
    length2 = vx * vx + vy * vy or 1.0
    for ox, oy in view.opp_pos:
        t = ((float(ox) - x) * vx + (float(oy) - y) * vy) / length2
        gap = math.hypot(float(ox) - (x + t * vx), float(oy) - (y + t * vy))
        if 0.0 < t < 1.0 and gap < clearance:
            return False
    return True


@dataclass
class TeamSettings:
    """The two-player teacher's margins (pitch units, steps); each player's own are ``player``'s."""

    pass_every: int = 8
    """With Pass asked, the carrier keeps the ball this many steps before it looks for a pass..."""
    hold_pass_every: int = 20
    """...and this many when Hold Ball is asked too (the ball is nobody's while a pass is in flight)."""
    hold_shot_share: float = 0.85
    """With Hold Ball and a Shot Type asked, the carrier shoots only once the team has held the ball for this
    share of the episode's steps (a shot hands the ball to the keeper; the criterion asks 80% held)."""
    hold_clearance: tuple[float, float] | None = (0.1, 3.0)
    """With Hold Ball asked, the carrier keeps this far from where an opponent can be, weighing each unit short
    of it as this many units of distance from its aim (None: the player's own ``clearance``)."""
    pass_pressure: float = 0.0
    """Above 0: the carrier passes when an opponent comes this near, and not by ``pass_every``; a rule on what the
    policy sees (the nearest opponent's distance), where the steps on the ball are not in its features..."""
    hold_pass_pressure: float = 0.0
    """...and this near when Hold Ball is asked too."""
    pass_range: tuple[float, float] = TWO_PLAYER_PASS_RANGE
    """It passes only to a teammate this far away..."""
    lane_clearance: float = TWO_PLAYER_LANE_CLEARANCE
    """...with no opponent within this of the line between them."""
    support_distance: float = 0.18
    """With Pass asked, the teammate stands about this far from the carrier, where opponents are fewest..."""
    hold_support_distance: float = 0.1
    """...and this near when Hold Ball is asked too (a short pass is in flight a few steps only)."""
    formation_weight: float = 2.0
    """The support spot's cost per unit of distance along x from the asked formation's target."""
    pincer: bool = True
    """Against an opposing carrier the player not chasing goal-side runs straight at the ball."""
    offside_margin: float = 0.02
    """The teammate waits for a pass at least this far short of the offside line."""
    spread_y: float = 0.12
    """With only a formation asked the two players stand this far either side of the pitch's long axis."""
    player: PlayerSettings | None = field(default_factory=lambda: PlayerSettings(free_sprint_share=None))
    """Each player's margins (None: :class:`PlayerSettings`' own); the pair's default carries the ball with no
    Move Type asked as with one (its passing drills were tuned so)."""


class TeamStylePlayer:
    """The two-player teacher: both of ``team_0``'s outfield players by rule, following every style parameter.

    * **Formation Type** alone: nothing asks for the ball; both players sprint to the asked third
      (``FORMATION_TARGETS``), one either side of the pitch's long axis, and stand there.
    * **Hold Ball**, **Pass**, **Shot Type** or **Move Type** asked: the player nearer to where the ball will
      be chases it (both do against an opposing carrier), and the carrier plays as the single-player teacher
      does (:class:`StylePlayer`: the asked move kind, into the asked shot zone and shooting, or to the
      asked formation's third and circling there with the ball, clear of the opponents). With a Shot Type
      and a formation it attacks only once the team's mean x stays in the formation's third; with Hold Ball
      it keeps ``hold_clearance`` from the opponents and shoots only after ``hold_shot_share`` of the steps
      on the ball.
    * **Pass**: every ``pass_every`` steps on the ball the carrier faces a teammate within ``pass_range``
      whose passing line is clear and presses short pass, keeping that direction until the ball leaves
      (gfootball picks the receiver by the direction); the teammate stands still for the pass, then runs to
      the ball. Without the ball the teammate keeps to a spot ``support_distance`` from the carrier, clear of
      the opponents and near the asked formation's x.

    ``act(env)`` returns one action per agent of the team, in the env's agent order; every action is legal
    under the env's action mask.
    """

    team = "team_0"

    def __init__(self, settings: TeamSettings | None = None) -> None:
        self.settings = settings or TeamSettings()
        self._players: list[StylePlayer] = []
        self.reset()

    def reset(self) -> None:
        for player in self._players:
            player.reset()
        self._held = 0  # steps the current carrier has had the ball
        self._receiver: int | None = None  # the agent our pass is played to, until it arrives or is lost
        self._pass_direction: int | None = None

    def act(self, env: Any) -> list[int]:
        env = getattr(env, "inner", env)
        view, style, pos, sticky, carrier = _read_team(env, self.team, self._players, self.settings.player)
        n = len(pos)
        if self._receiver is not None:
            being_played = carrier is not None and carrier != self._receiver  # the passer has not kicked yet
            if not being_played and (carrier is not None or view.owner == OWNER_OPP or view.game_mode != 0):
                self._receiver = None  # the pass arrived, or it is lost
        formation = next((name for name in FORMATION_TARGETS if style.get(name, 0.0) >= 0.5), None)
        asked = {name for name, value in style.items() if value >= 0.5}
        if not asked & {"hold_ball", "pass", "shot_goal_area", "shot_penalty_area", "move_run", "move_dribble"}:
            return [self._players[k]._go_to(
                (FORMATION_TARGETS[formation] if formation else pos[k][0], (-1.0 if k % 2 == 0 else 1.0) * self.settings.spread_y),
                *pos[k], sticky[k]) for k in range(n)]
        if carrier is None:
            self._held = 0
            return self._without_ball(view, style, formation, pos, sticky)
        self._held += 1
        return [self._carrier(view, style, formation, k, pos, sticky[k], env) if k == carrier
                else self._support(view, style, formation, k, carrier, pos, sticky[k]) for k in range(n)]

    # ------------------------------------------------------------------ roles
    def _without_ball(self, view, style, formation, pos, sticky) -> list[int]:
        n = len(pos)
        bx, by = self._players[0]._ball_ahead(view)
        if self._receiver is not None and view.owner == OWNER_NONE:
            chaser = self._receiver  # our pass in flight: its receiver goes for it
        else:
            chaser = int(np.argmin([math.hypot(bx - x, by - y) for x, y in pos]))
        actions = []
        for k in range(n):
            if k == chaser:
                actions.append(self._players[k]._chase(view, *pos[k], sticky[k]))
            elif view.owner == OWNER_OPP and self.settings.pincer:
                # The other player goes straight at the ball, while the chaser blocks the way to our goal.
                actions.append(self._players[k]._run_at(bx, by, *pos[k], sticky[k]))
            elif view.owner == OWNER_OPP:
                actions.append(self._players[k]._chase(view, *pos[k], sticky[k]))
            else:
                actions.append(self._support(view, style, formation, k, None, pos, sticky[k]))
        return actions

    def _carrier(self, view, style, formation, k, pos, sticky, env) -> int:
        s = self.settings
        x, y = pos[k]
        if self._receiver is not None:
            return self._pass_direction or IDLE  # keep the pass's direction until the ball leaves
        hold = style.get("hold_ball", 0.0) >= 0.5
        if s.pass_pressure > 0.0:
            due = StylePlayer._nearest_opponent(view, x, y) <= (s.hold_pass_pressure if hold else s.pass_pressure)
        else:
            due = self._held >= (s.hold_pass_every if hold else s.pass_every)
        if style.get("pass", 0.0) >= 0.5 and due:
            mate = min((j for j in range(len(pos)) if j != k),
                       key=lambda j: math.hypot(pos[j][0] - x, pos[j][1] - y))
            mx, my = pos[mate]
            if (s.pass_range[0] <= math.hypot(mx - x, my - y) <= s.pass_range[1]
                    and _lane_clear(view, x, y, mx, my, s.lane_clearance)):
                face = direction_action(mx - x, my - y)
                if not sticky[face - 1]:  # sticky bits 0-7 are direction actions 1-8
                    return face
                self._receiver, self._pass_direction, self._held = mate, face, 0
                return A_SHORT_PASS
        carry_style = dict(style)
        stats = env.team_stats(self.team)
        duration = env.scenario.game_duration
        if hold and stats.hold_steps < s.hold_shot_share * duration:
            carry_style = {name: value for name, value in style.items() if not name.startswith("shot_")}
        if formation is not None:
            carry_style[_FORMATION_AREAS[formation]] = 1.0  # the carrier heads for the formation's third...
        player = self._players[k]
        # ...and with a Shot Type too, attacks once the team's mean x stays in that third (StylePlayer._paced).
        paced, wait = player._paced(carry_style, stats, duration, x, y,
                                    [pos[j] for j in range(len(pos)) if j != k])
        return player._carry(view, paced, x, y, sticky, stats.moves, wait, s.hold_clearance if hold else None)

    def _support(self, view, style, formation, k, carrier, pos, sticky) -> int:
        s = self.settings
        x, y = pos[k]
        player = self._players[k]
        if carrier is not None and self._receiver == k:
            return player._go_to((x, y), x, y, sticky)  # the pass is played to us: stand, so it is aimed here
        fx = FORMATION_TARGETS[formation] if formation else None
        if carrier is not None and style.get("pass", 0.0) >= 0.5:
            cx, cy = pos[carrier]
            radius = s.hold_support_distance if style.get("hold_ball", 0.0) >= 0.5 else s.support_distance
            # Onside: no nearer the goal line than both the ball and the second-last opponent.
            line = max(sorted(float(ox) for ox, _ in view.opp_pos)[-2], float(view.ball[0])) - s.offside_margin
            best, best_score = (min(cx, line), cy), -math.inf
            for sector in range(16):
                a = sector * math.pi / 8
                tx, ty = cx + radius * math.cos(a), cy + radius * math.sin(a)
                if abs(ty) > _TOUCHLINE_Y - 0.04 or abs(tx) > 0.95 or tx > line:
                    continue
                clear = min(math.hypot(tx - float(ox), ty - float(oy)) for ox, oy in view.opp_pos)
                score = (min(clear, 0.2) - 0.3 * math.hypot(tx - x, ty - y)
                         - (s.formation_weight * abs(tx - fx) if fx is not None else 0.0))
                if score > best_score:
                    best, best_score = (tx, ty), score
            return player._go_to(best, x, y, sticky)
        if carrier is not None:
            # Level with the carrier (or at the formation's x), on the other side of the pitch's long axis.
            return player._go_to((fx if fx is not None else pos[carrier][0], -0.5 * pos[carrier][1]), x, y, sticky)
        return player._go_to((fx if fx is not None else x, y), x, y, sticky)


# --------------------------------------------------------------------------- 5v5
def _lerp(low: float, high: float, t: float) -> float:
    return low + (high - low) * min(max(t, 0.0), 1.0)


@dataclass
class SquadSettings:
    """The 5v5 teacher's margins (pitch units, steps); each style Float moves a margin between its two ends."""

    formation_x: tuple[float, float] = (-0.55, 0.4)
    """The team's line along the pitch at Formation 0 and 1 (Table 12's formation is the outfield mean x)..."""
    follow_ball: float = 0.35
    """...moved this share of the ball's x toward it."""
    spread_y: tuple[float, float] = (0.02, 0.36)
    """How far the wide players stand from the pitch's long axis at Spacing 0 and 1..."""
    depth: tuple[float, float] = (0.0, 0.25)
    """...and how far ahead of and behind the line the front and back players stand."""
    pass_every: tuple[float, float] = (70.0, 6.0)
    """Steps on the ball before the carrier looks for a pass, at Pass 0 and 1, times ``hold_pass``..."""
    hold_pass: tuple[float, float, float] = (0.25, 1.5, 2.0)
    """...a factor that Hold Ball moves through these values at 0, 0.5 and 1 (at 0 the ball is moved on six times as
    soon as at 0.5: with a factor of 1 there the team held the ball on 0.48 of the steps against 0.42 at 0.5)."""
    pressed_pass: float = 0.05
    """...and, at any Pass above 0, as soon as an opponent is nearer than this."""
    pass_range: tuple[float, float] = PASS_RANGE
    """It passes only to a teammate this far away, with no opponent within ``lane_clearance`` of the line (by
    default the margins that ``grf_5v5_v3``'s pass-lane features call open)."""
    lane_clearance: float = LANE_CLEARANCE
    pass_back: float = 0.05
    """In the opponents' half, when the carrier attacks (see ``shoot_from_goal``) and no opponent presses it, it
    passes only to a teammate at most this far behind it (a pass back from the edge of the final third undid
    the attack)."""
    pass_timeout: int = 6
    """A pass the engine has not played this many steps after it was pressed is given up (the carrier would
    otherwise keep running the pass's way)."""
    shoot_from_goal: float = 0.3
    """At Goal from this on (or a Shot Type asked) the carrier heads for a shot zone and shoots; below it, for
    the front of the formation's line, and keeps the ball there."""
    long_shot: tuple[float, float] = (0.62, 0.2)
    """With no Shot Type asked, the attacking carrier shoots from outside the penalty area, as soon as it is this
    far up the pitch and this near its long axis (with one asked it shoots from that zone only)."""
    pressers: tuple[float, float] = (0.0, 4.0)
    """Players who go for an opposing carrier at Get Possession 0 and 1 (the rest keep their spots; at 0 only a
    loose ball is chased)."""
    hold_clearance: tuple[float, float] = (0.1, 2.0)
    """Above Hold Ball 0.5 the carrier keeps farther from where opponents can get to, up to this distance and
    weight at Hold Ball 1 (at 0.5 and below: the player's own ``clearance`` and ``clearance_weight``)."""
    mixed_move: str = "run"
    """The move kind when several Move Type options are asked (the one asked when only one is; with none asked,
    the carry's free sprints, :attr:`PlayerSettings.free_sprint_share`)."""
    last_man_from: float = 0.6
    """At Lose Goal from this on one player stays back as the last defender, at ``last_man_x``."""
    last_man_x: float = -0.7
    offside_margin: float = 0.02
    player: PlayerSettings | None = field(
        default_factory=lambda: PlayerSettings(clearance_weight=0.3, penalty_shot_x=0.69))
    """Each player's margins (None: :class:`PlayerSettings`' own); the team's default weighs the clearance from
    opponents 0.3 (1.5 in the drills): among five of them the carrier otherwise turns back toward its own goal;
    and it shoots from anywhere in the penalty area (from x 0.8 in the drills): five defenders take the ball at
    the box's edge."""


class SquadStylePlayer:
    """The 5v5 teacher: one team's four outfield players by rule (gfootball's AI keeps goal), following each
    style Float in proportion and the Shot and Move Type options.

    * **Formation** sets the team's line along the pitch (``formation_x``, following the ball by
      ``follow_ball``); **Spacing** how wide and deep the players stand about it.
    * **Get Possession**: that many players (``pressers``) go for an opposing carrier, the nearest goal-side,
      the others straight at the ball; the rest keep their spots. A loose ball is chased by the nearest.
    * With the ball the carrier plays the single-player teacher's carry (:class:`StylePlayer`): toward the asked
      shot zone and shooting (none asked: from outside the box, ``long_shot``) at **Goal** from
      ``shoot_from_goal``, else to the front of the line and circling there; in the asked **Move Type** (none
      asked: sprinting in up to ``free_sprint_share`` of the moves, running otherwise).
    * **Pass** (and **Hold Ball**, against it) sets how long the carrier keeps the ball before it passes to the
      most forward teammate in range with a clear lane (attacking in the opponents' half, none more than
      ``pass_back`` behind it); under pressure it passes at once. The receiver stands
      still for the pass, then runs to the ball. Above Hold Ball 0.5 the carrier also keeps farther from the
      opponents (``hold_clearance``).
    * **Lose Goal** from ``last_man_from``: one player stays back as the last defender.

    ``team`` is ``team_0`` or ``team_1`` (each team's view is in its own frame). ``act(env)`` returns one action
    per agent of the team; every action is legal under the env's action mask.
    """

    def __init__(self, settings: SquadSettings | None = None, team: str = "team_0") -> None:
        self.settings = settings or SquadSettings()
        self.team = team
        self._players: list[StylePlayer] = []
        self.reset()

    def reset(self) -> None:
        for player in self._players:
            player.reset()
        self._held = 0
        self._receiver: int | None = None
        self._pass_direction: int | None = None
        self._pass_steps = 0  # steps since the pass was pressed

    def act(self, env: Any) -> list[int]:
        env = getattr(env, "inner", env)
        view, style, pos, sticky, carrier = _read_team(env, self.team, self._players, self.settings.player)
        n = len(pos)
        if self._receiver is not None:
            self._pass_steps += 1
            being_played = carrier is not None and carrier != self._receiver
            if (not being_played and (carrier is not None or view.owner == OWNER_OPP or view.game_mode != 0)) or (
                    being_played and self._pass_steps > self.settings.pass_timeout):
                self._receiver = None  # the pass arrived or is lost, or the engine did not play it
                self._held = 0  # (then the carrier plays on for as long as before it looks again)
        spots, back = self._spots(view, style, pos)
        if carrier is None:
            self._held = 0
            return self._without_ball(view, style, pos, sticky, spots, back)
        self._held += 1
        actions = []
        for k in range(n):
            if k == carrier:
                actions.append(self._carrier(view, style, k, pos, sticky[k], env))
            elif self._receiver == k:
                actions.append(self._players[k]._go_to(pos[k], *pos[k], sticky[k]))  # stand: the pass aims here
            else:
                actions.append(self._players[k]._go_to(spots[k], *pos[k], sticky[k]))
        return actions

    def _line(self, view, style) -> float:
        s = self.settings
        return _lerp(*s.formation_x, style.get("formation", 0.5)) + s.follow_ball * float(view.ball[0])

    def _spots(self, view, style, pos) -> tuple[list[tuple[float, float]], int | None]:
        """Each player's place in the shape (front, two wide, back about the line) and who holds the back spot
        (None with fewer players than spots)."""
        s = self.settings
        n = len(pos)
        line = self._line(view, style)
        wide = _lerp(*s.spread_y, style.get("spacing", 0.5))
        deep = _lerp(*s.depth, style.get("spacing", 0.5))
        by = float(view.ball[1])
        offside = max(sorted(float(ox) for ox, _ in view.opp_pos)[-2], float(view.ball[0])) - s.offside_margin
        shape = [(line + deep, 0.5 * by), (line, by - wide), (line, by + wide), (line - deep, 0.5 * by)]
        if style.get("lose_goal", 0.0) >= s.last_man_from:
            shape[-1] = (s.last_man_x, 0.3 * by)
        shape = [(max(min(x, offside, 0.9), -0.9), max(min(y, _TOUCHLINE_Y - 0.04), -_TOUCHLINE_Y + 0.04))
                 for x, y in shape]
        # Players take the spots in order of their own x (the most forward takes the front spot), which keeps
        # each on one spot while the shape moves.
        order = sorted(range(n), key=lambda k: -pos[k][0])
        rank = {k: r for r, k in enumerate(order)}
        spots = [shape[min(rank[k], len(shape) - 1)] for k in range(n)]
        return spots, (order[len(shape) - 1] if n >= len(shape) else None)

    def _without_ball(self, view, style, pos, sticky, spots, back) -> list[int]:
        s = self.settings
        n = len(pos)
        bx, by = self._players[0]._ball_ahead(view)
        near = sorted(range(n), key=lambda k: math.hypot(bx - pos[k][0], by - pos[k][1]))
        if self._receiver is not None and view.owner == OWNER_NONE:
            near.remove(self._receiver)
            near.insert(0, self._receiver)  # our pass in flight: its receiver goes for it
        count = 1
        if view.owner == OWNER_OPP:
            count = int(round(_lerp(*s.pressers, style.get("get_possession", 0.5))))
        last_man = back if style.get("lose_goal", 0.0) >= s.last_man_from else None  # stays back
        chasers = [k for k in near if k != last_man][:count]
        actions = []
        for k in range(n):
            x, y = pos[k]
            if chasers and k == chasers[0]:
                actions.append(self._players[k]._chase(view, x, y, sticky[k]))
            elif k in chasers:
                actions.append(self._players[k]._run_at(bx, by, x, y, sticky[k]))
            else:
                actions.append(self._players[k]._go_to(spots[k], x, y, sticky[k]))
        return actions

    def _carrier(self, view, style, k, pos, sticky, env) -> int:
        s = self.settings
        x, y = pos[k]
        if self._receiver is not None:
            return self._pass_direction or IDLE
        passing = style.get("pass", 0.5)
        factor = float(np.interp(style.get("hold_ball", 0.5), (0.0, 0.5, 1.0), s.hold_pass))
        every = _lerp(*s.pass_every, passing) * factor
        pressed = StylePlayer._nearest_opponent(view, x, y) < s.pressed_pass
        zones = [z for z in ("shot_goal_area", "shot_penalty_area") if style.get(z, 0.0) >= 0.5]
        attacks = bool(zones) or style.get("goal", 0.5) >= s.shoot_from_goal
        if passing > 0.0 and (self._held >= every or pressed):
            behind = s.pass_back if attacks and x >= 0.0 and not pressed else math.inf
            mates = [j for j in range(len(pos)) if j != k and pos[j][0] >= x - behind
                     and s.pass_range[0] <= math.hypot(pos[j][0] - x, pos[j][1] - y) <= s.pass_range[1]
                     and _lane_clear(view, x, y, *pos[j], s.lane_clearance)]
            if mates:
                mate = max(mates, key=lambda j: pos[j][0])
                face = direction_action(pos[mate][0] - x, pos[mate][1] - y)
                if not sticky[face - 1]:
                    return face
                self._receiver, self._pass_direction, self._held, self._pass_steps = mate, face, 0, 0
                return A_SHORT_PASS
        # One move kind: the only one asked, else ``mixed_move`` if asked, else running (Table 12's baseline asks
        # all three); with none asked, no kind: the carry sprints in up to its free share, so that no kind's
        # criterion is met unasked.
        kinds = [kind for kind in ("run", "dribble", "sprint") if style.get(f"move_{kind}", 0.0) >= 0.5]
        kind = kinds[0] if len(kinds) == 1 else s.mixed_move if s.mixed_move in kinds else "run"
        carry_style = {f"move_{kind}": 1.0} if kinds else {}
        if attacks:
            carry_style[zones[-1] if zones else "shot_penalty_area"] = 1.0
        else:
            line = self._line(view, style)
            third = "front" if line >= 1 / 3 else "middle" if line >= -1 / 3 else "back"
            carry_style[f"area_x_{third}"] = 1.0
        player = self._players[k]
        if player._after_shot > 0:
            player._after_shot -= 1
            return direction_action(1.0 - x, -y)
        if attacks and not zones and x >= s.long_shot[0] and abs(y) <= s.long_shot[1]:
            return player._shoot(x, y, sticky)
        return player._carry(view, carry_style, x, y, sticky, env.team_stats(self.team).moves,
                             clearance=self._clearance(player.settings, style.get("hold_ball", 0.5)))

    def _clearance(self, player: PlayerSettings, hold: float) -> tuple[float, float]:
        """The carrier's (distance, weight) from the opponents at Hold Ball ``hold`` (see ``hold_clearance``)."""
        t = 2.0 * hold - 1.0
        keep, weight = self.settings.hold_clearance
        return _lerp(player.clearance, keep, t), _lerp(player.clearance_weight, weight, t)


class SquadTeacher:
    """The 5v5 teacher for every agent of the env: a :class:`SquadStylePlayer` for each of its teams (``team_0``
    alone against the built-in AI, both in self-play). ``act(env)`` returns one action per agent in the env's
    agent order."""

    def __init__(self, settings: SquadSettings | None = None) -> None:
        self.settings = settings
        self._teams: dict[str, SquadStylePlayer] = {}

    def reset(self) -> None:
        for player in self._teams.values():
            player.reset()

    def act(self, env: Any) -> list[int]:
        inner = getattr(env, "inner", env)
        actions: list[int] = []
        for team in inner.teams:
            if team not in self._teams:
                self._teams[team] = SquadStylePlayer(self.settings, team=team)
            actions += self._teams[team].act(inner)
        return actions
