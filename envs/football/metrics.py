"""Per-team episode statistics and in-game metrics (paper Table 12).

:class:`TeamStats` is the *episode record* of one team: the environment
updates it from each step's events, reports :meth:`TeamStats.metrics` in
``infos`` at the episode's end, and the success criteria of
:mod:`envs.football.success` judge it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from envs.football.events import StepEvents
from envs.football.features import ON_BALL_FINE_STEPS, ON_BALL_STEPS, POS_SCALE

MOVE_KINDS = ("run", "dribble", "sprint")


@dataclass
class TeamStats:
    """Counts and sums over one episode, for one team."""

    steps: int = 0
    goals_for: int = 0
    goals_against: int = 0
    shots: int = 0
    shots_goal_area: int = 0
    shots_penalty_area: int = 0
    goal_shot_zones: list[str | None] = field(default_factory=list)
    passes: int = 0
    hold_steps: int = 0
    possession_won: int = 0
    possession_lost: int = 0
    moves: dict[str, int] = field(default_factory=lambda: dict.fromkeys(MOVE_KINDS, 0))
    sum_x: float = 0.0
    sum_y: float = 0.0
    sum_spacing: float = 0.0

    def update(self, events: StepEvents) -> None:
        self.steps += 1
        self.goals_for += events.goals_for
        self.goals_against += events.goals_against
        if events.shot_zone is not None:
            self.shots += 1
            self.shots_goal_area += events.shot_zone == "goal_area"
            self.shots_penalty_area += events.shot_zone == "penalty_area"
        if events.goals_for:
            self.goal_shot_zones.extend([events.goal_shot_zone] * events.goals_for)
        self.passes += events.pass_completed
        self.hold_steps += events.holds_ball
        self.possession_won += events.possession_won
        self.possession_lost += events.possession_lost
        if events.carrier_move is not None:
            self.moves[events.carrier_move] += 1
        self.sum_x += events.mean_x
        self.sum_y += events.mean_y
        self.sum_spacing += events.spacing

    # ------------------------------------------------------------ summaries
    @property
    def mean_x(self) -> float:
        return self.sum_x / max(self.steps, 1)

    @property
    def mean_y(self) -> float:
        return self.sum_y / max(self.steps, 1)

    @property
    def hold_ratio(self) -> float:
        return self.hold_steps / max(self.steps, 1)

    def move_ratio(self, kind: str) -> float:
        total = sum(self.moves.values())
        return self.moves[kind] / total if total else 0.0

    def metrics(self) -> dict[str, float]:
        """The in-game metrics of Table 12, plus mean positions."""
        margin = self.goals_for - self.goals_against  # the result so far; final at the match's end
        return {
            "win": float(margin > 0),
            "draw": float(margin == 0),
            "loss": float(margin < 0),
            "score": float(self.goals_for),
            "goals_conceded": float(self.goals_against),
            "shots": float(self.shots),
            "passes": float(self.passes),
            "hold_ball": self.hold_ratio,
            "goal_area_shots": float(self.shots_goal_area),
            "penalty_area_shots": float(self.shots_penalty_area),
            "possession_won": float(self.possession_won),
            "possession_lost": float(self.possession_lost),
            "spacing": self.sum_spacing / max(self.steps, 1),
            # Table 12 reports formation in [0, 1]: 0 on the own goal line, 1 on the opponent's.
            "formation": (self.mean_x + 1.0) / 2.0,
            "run_ratio": self.move_ratio("run"),
            "dribble_ratio": self.move_ratio("dribble"),
            "sprint_ratio": self.move_ratio("sprint"),
            "mean_x": self.mean_x,
            "mean_y": self.mean_y,
        }

    def to_json(self) -> dict:
        return asdict(self)

    def copy(self) -> "TeamStats":
        """An independent copy (a mark to measure later steps from, :meth:`since`)."""
        return TeamStats(**{**asdict(self), "moves": dict(self.moves), "goal_shot_zones": list(self.goal_shot_zones)})

    def since(self, earlier: "TeamStats") -> "TeamStats":
        """The record of the steps played after ``earlier`` (a :meth:`copy` of this record, taken then)."""
        values = {}
        for name, value in asdict(self).items():
            before = getattr(earlier, name)
            if name == "moves":
                values[name] = {kind: value[kind] - before.get(kind, 0) for kind in value}
            elif name == "goal_shot_zones":
                values[name] = list(value[len(before):])
            else:
                values[name] = value - before
        return TeamStats(**values)


def memory_values(stats: TeamStats, on_ball: int) -> list[float]:
    """The features' ``episode_memory`` group (in the order of ``features.MEMORY``), the team's episode so far:
    its outfield's mean position (scaled as positions), the share of the steps it held the ball, the share of its
    carriers' moves of each kind (run, dribble, sprint), and how many steps one of its agents has now had the
    ball without a break, on two scales (up to 200 and up to 20 steps)."""
    return [stats.mean_x * float(POS_SCALE[0]), stats.mean_y * float(POS_SCALE[1]), stats.hold_ratio,
            *(stats.move_ratio(kind) for kind in MOVE_KINDS),
            min(on_ball, ON_BALL_STEPS) / ON_BALL_STEPS, min(on_ball, ON_BALL_FINE_STEPS) / ON_BALL_FINE_STEPS]
