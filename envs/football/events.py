"""Football events detected from consecutive raw observations.

The rules (all from the observation alone, so they hold for agent and
built-in-AI players alike and can be checked on recorded data):

* **goal**: a team's score went up.
* **possession**: the last team to own the ball changed (moments when
  nobody owns it are skipped); a change that happens while play is stopped
  (a throw-in, a goal kick awarded) is not a won or lost possession.
* **completed pass**: the ball went from one player to a different player of
  the same team, the new owner getting it in open play.
* **shot**: within ``SHOT_WINDOW`` steps of a player releasing the ball, the
  ball travels towards the opponent's goal at ``SHOT_MIN_SPEED`` or faster on
  a line that meets the goal line within ``SHOT_AIM_MARGIN`` of a post.
  It is placed where the shooter released the ball (``pitch.shot_zone``).
* **carrier move**: the ball carrier, if an agent controls it, moves with a
  direction held: ``sprint`` if sprinting, else ``dribble`` if dribbling,
  else ``run``.
* **shot turnover** (for the v2 rewards): a possession lost after the team's
  own detected shot, before any of its players touched the ball again (the
  keeper's save, a block), is flagged, and so is the team's next possession
  won. After a shot from the penalty area (the goal area included),
  ``shot_move`` holds the carrier's move before the shot until the team owns
  the ball again; ``first_zone_shot`` marks the team's first shot of the
  episode from each zone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.football import pitch
from envs.football.features import STICKY_DRIBBLE, STICKY_SPRINT
from envs.football.team_view import OWNER_NONE, OWNER_OWN, TeamView

SHOT_MIN_SPEED = 0.03  # pitch units per step: about 16 m/s
SHOT_WINDOW = 4  # steps after the release
SHOT_AIM_MARGIN = 0.06  # beyond the post, pitch units


@dataclass
class StepEvents:
    """What one team did during one step, in its own frame."""

    goals_for: int = 0
    goals_against: int = 0
    possession_won: bool = False
    possession_lost: bool = False
    pass_completed: bool = False
    shot_zone: str | None = None  # "goal_area", "penalty_area" or "outside" when a shot was detected
    goal_shot_zone: str | None = None  # on a goal, where its last shot was taken
    holds_ball: bool = False
    carrier_move: str | None = None  # "run", "dribble" or "sprint"
    mean_x: float = 0.0  # outfield players
    mean_y: float = 0.0
    spacing: float = 0.0
    match_over: bool = False
    result: int = 0  # at match end: 1 win, 0 draw, -1 loss
    steps_left: int = 0  # steps of the episode left after this one
    in_possession: bool = False  # the team touched the ball last (also while its own pass is in flight)
    flight_move: str | None = None  # while the team's own pass or shot is in flight: how its carrier last moved
    prev_mean_x: float = 0.0  # the outfield mean position one step before (the first step: this step's)
    prev_mean_y: float = 0.0
    score_margin: int = 0  # the team's goals minus the opponent's so far, this step's included
    possession_lost_to_shot: bool = False  # lost after the team's own shot, before it touched the ball again
    possession_won_after_shot: bool = False  # the first possession won back after such a loss
    shot_move: str | None = None  # after the team's shot from the penalty area: the carrier's last move before it
    first_zone_shot: bool = False  # this step's shot is the team's first of the episode from its zone


@dataclass
class _Release:
    player: int
    x: float
    y: float
    steps: int = 0


class EventDetector:
    """Turns each step's pair of team views into one :class:`StepEvents` per team."""

    def __init__(self, spacing_fn) -> None:
        self._spacing = spacing_fn
        self.reset()

    def reset(self) -> None:
        self._last_owner: tuple[int, int] | None = None  # (side, player)
        self._release: list[_Release | None] = [None, None]
        self._last_shot_zone: list[str | None] = [None, None]
        self._prev: list[TeamView] | None = None
        self._prev_means: list[tuple[float, float] | None] = [None, None]
        self._last_move: list[str | None] = [None, None]
        self._shot_turnover: list[bool] = [False, False]
        self._shot_in_play: list[bool] = [False, False]  # a detected shot the team has not touched since
        self._zones_shot_from: list[set[str]] = [set(), set()]
        self._shot_move: list[str | None] = [None, None]

    def step(self, views: list[TeamView], match_over: bool) -> list[StepEvents]:
        """Events of the step that produced ``views`` (one per side); call once per env step, after reset with the first views."""
        prev = self._prev
        self._prev = views
        events = [self._team_basics(view, match_over) for view in views]
        for side, event in enumerate(events):
            before = self._prev_means[side] or (event.mean_x, event.mean_y)
            event.prev_mean_x, event.prev_mean_y = before
            self._prev_means[side] = (event.mean_x, event.mean_y)
        if prev is None:  # the episode's first observation: only remember who has the ball
            if views[0].owner != OWNER_NONE:
                self._last_owner = (0 if views[0].owner == OWNER_OWN else 1, views[0].owner_player)
            self._flight(events)
            return events
        for side in (0, 1):
            gained = views[side].score_own - prev[side].score_own
            events[side].goals_for = gained
            events[1 - side].goals_against = gained
        self._possession(views, events)
        for side in (0, 1):
            self._shots(side, prev[side], views[side], events[side])
        for side in (0, 1):
            if events[side].goals_for:
                events[side].goal_shot_zone = self._last_shot_zone[side]
                self._last_shot_zone = [None, None]
        self._flight(events)
        return events

    def _flight(self, events: list[StepEvents]) -> None:
        """Possession by last touch, and the carrier's last move while the team's own ball is in flight."""
        for side, event in enumerate(events):
            event.in_possession = self._last_owner is not None and self._last_owner[0] == side
            if event.holds_ball:
                self._shot_move[side] = None
                self._shot_in_play[side] = False
            event.shot_move = self._shot_move[side]
            if event.carrier_move is not None:
                self._last_move[side] = event.carrier_move
            elif not event.in_possession:
                self._last_move[side] = None
            elif not event.holds_ball:
                event.flight_move = self._last_move[side]

    def _team_basics(self, view: TeamView, match_over: bool) -> StepEvents:
        outfield = view.own_pos[1:]
        x_sum, y_sum = outfield.sum(axis=0)  # np.mean costs several times more at this size
        events = StepEvents(
            holds_ball=view.owner == OWNER_OWN,
            mean_x=float(x_sum) / len(outfield),
            mean_y=float(y_sum) / len(outfield),
            spacing=self._spacing(view),
            match_over=match_over,
            steps_left=view.steps_left,
            score_margin=int(view.score_own - view.score_opp),
        )
        if match_over:
            events.result = int(np.sign(view.score_own - view.score_opp))
        if view.owner == OWNER_OWN:
            slot = np.flatnonzero(view.controlled == view.owner_player)
            if len(slot):
                sticky = view.sticky[slot[0]]
                if sticky[:8].any():
                    if sticky[STICKY_SPRINT]:
                        events.carrier_move = "sprint"
                    elif sticky[STICKY_DRIBBLE]:
                        events.carrier_move = "dribble"
                    else:
                        events.carrier_move = "run"
        return events

    def _possession(self, views: list[TeamView], events: list[StepEvents]) -> None:
        left = views[0]
        if left.owner == OWNER_NONE:
            return
        side = 0 if left.owner == OWNER_OWN else 1
        owner = (side, left.owner_player)
        last, self._last_owner = self._last_owner, owner
        if last is None or last == owner or left.game_mode != 0:
            return
        if last[0] == side:
            events[side].pass_completed = True
        else:
            events[side].possession_won = True
            events[1 - side].possession_lost = True
            if self._shot_in_play[1 - side]:
                events[1 - side].possession_lost_to_shot = True
                self._shot_in_play[1 - side] = False
                self._shot_turnover[1 - side] = True
            if self._shot_turnover[side]:
                events[side].possession_won_after_shot = True
                self._shot_turnover[side] = False
            self._last_shot_zone[1 - side] = None

    def _shots(self, side: int, prev: TeamView, view: TeamView, events: StepEvents) -> None:
        if prev.owner == OWNER_OWN and view.owner != OWNER_OWN:
            x, y = prev.own_pos[prev.owner_player]
            self._release[side] = _Release(prev.owner_player, float(x), float(y))
        release = self._release[side]
        if release is None:
            return
        if view.owner != OWNER_NONE:
            self._release[side] = None
            return
        release.steps += 1
        if release.steps > SHOT_WINDOW:
            self._release[side] = None
            return
        vx, vy = view.ball_dir[0], view.ball_dir[1]
        if vx <= 0 or np.hypot(vx, vy) < SHOT_MIN_SPEED:
            return
        y_at_goal = view.ball[1] + vy * (1.0 - view.ball[0]) / vx
        if abs(y_at_goal) > pitch.GOAL_HALF_WIDTH + SHOT_AIM_MARGIN:
            return
        zone = pitch.shot_zone(release.x, release.y) or "outside"
        events.shot_zone = zone
        self._last_shot_zone[side] = zone
        self._shot_in_play[side] = True
        if zone not in self._zones_shot_from[side]:
            self._zones_shot_from[side].add(zone)
            events.first_zone_shot = True
        if zone != "outside":
            self._shot_move[side] = self._last_move[side]
        self._release[side] = None
