"""Every scenario as one object: what it is, how its env is built and how its episodes are read.

A :class:`Scenario` holds everything the rest of the project needs to know of a
scenario: its CLI name, style spec and env versions; how to build its env (a
PettingZoo ``ParallelEnv`` whose agents observe ``{"observation", "style",
"action_mask"}``); the team the learner plays; the indicator each style
parameter is read against; how a team's episode stats are read from the env,
turned into named metrics and judged against a target (paper appendix D.1,
Tables 3 and 10); and the text and combination sets that translators and
evaluation use. Code passes the object; :func:`get_scenario` finds one by name.

The four built-in scenarios are defined at the bottom of this module.
:func:`register_scenario` adds another (``docs/extending.md`` shows one).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Callable, Mapping

from envs.styles import GRF_5V5, GRF_SINGLE_PLAYER, GRF_TWO_PLAYER, HIGHWAY, SPECS, StyleSpec

MEETS = "meets"
"""Indicator metric meaning "the episode met this option's Table 10 criterion" (0 or 1)."""


@dataclass(frozen=True)
class Indicator:
    """The metric a style parameter is read against, how to show it, and how the parameter should move it."""

    metric: str
    """Key of :meth:`Scenario.metrics`, or :data:`MEETS`."""
    label: str
    unit: str = ""
    scale: float = 1.0
    """Shown value = metric x scale (ratios as percentages)."""
    direction: int = +1
    """+1: the metric rises with the parameter (the paper's direction); -1: it falls."""
    needed: float = 0.0
    """Least difference between the extreme settings' means, in ``direction``, that counts as responding."""
    response_metric: str | None = None
    """The metric controllability reads instead of ``metric`` (:data:`MEETS` for criterion-judged options)."""

    @property
    def controlled_metric(self) -> str:
        return self.response_metric or self.metric


EnvFactory = Callable[..., Any]
"""``factory(version, **kwargs)``: the scenario's ``ParallelEnv`` of that version."""
StatsReader = Callable[[Any, str], dict]
"""``reader(env, team)``: the team's episode stats so far, as plain JSON."""
MetricsReader = Callable[[Mapping[str, Any]], dict]
"""``metrics(stats)``: the stats as named numbers."""
Criteria = Callable[[Mapping[str, float], Mapping[str, Any]], dict]
"""``criteria(target, stats)``: each targeted parameter's verdict (raises on a target that asks for nothing)."""


@dataclass(frozen=True)
class DemoSetup:
    """What ``lcmsp demo`` plays when no instruction is given, and what it always shows."""

    instructions: tuple[str, ...]
    """Dataset instruction ids."""
    metrics: tuple[str, ...]
    """Metrics printed for every episode, besides those of the targeted parameters."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """One scenario (see the module docstring).

    It pickles as its fields, and unpickling registers it where it is not yet
    (a spawned training worker gets the scenario its trainer was given).
    """

    name: str
    """CLI name, e.g. ``grf-single-player``."""
    spec: StyleSpec
    versions: tuple[int, ...]
    """The env versions that exist (a behaviour change gets a new one; the old stays for its policies)."""
    env_factory: EnvFactory
    learner_team: str
    """The team whose stats evaluation reads and whose style instructions set."""
    n_actions: int
    indicators: Mapping[str, Indicator]
    """Style parameter -> its indicator (Table 3, Table 10's inputs, Table 12)."""
    stats_reader: StatsReader
    metrics_reader: MetricsReader
    mark_reader: Callable[[Any, str], Any] | None = None
    """``mark(env, team)``: where the team's stats stand now, for :meth:`stats_since` (a segment's start)."""
    since_reader: Callable[[Any, str, Any], dict] | None = None
    """``since(env, team, mark)``: the stats of the steps played since ``mark``, in the form of :meth:`stats`."""
    criteria: Criteria | None = None
    """Table 10's criteria; None when the scenario has none (5v5 is judged by in-game metrics)."""
    precondition: Callable[[Mapping[str, Any]], bool] | None = None
    """What every successful episode also needs (highway: no collision)."""
    adapter: str = "teams"
    """How the learner sees the env as arrays (``marl.adapters.ADAPTERS``): ``teams`` (an env built like the
    football ones, one slot per agent of its teams) or ``one_agent`` (an env like highway's)."""
    description: str = ""
    """A paragraph on the scenario, for translators' prompts."""
    subject: str = ""
    """Who the instructions address, e.g. "a car on a multi-lane highway"."""
    combination_sets: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Table 8: set name -> the meta-behaviours (Float names and option-group names) its targets set."""
    tactics: tuple[str, ...] = ()
    """Named tactics its instructions ask for instead of targets (5v5, paper D.4.3)."""
    opponents: tuple[str, ...] = ()
    """Who the other team can be (5v5: ``builtin_ai`` or ``policy``); empty when it is fixed."""
    self_play: bool = False
    """Training plays against a pool of its own snapshots."""
    train_defaults: Mapping[str, Any] = field(default_factory=dict)
    """``TrainConfig`` overrides of this scenario's family (dotted names)."""
    demo: DemoSetup | None = None
    """Set when ``lcmsp demo`` can play the scenario."""
    max_steps: int | None = None
    """Steps of a full episode."""
    builtin_opponent: bool = False
    """The other team can be gfootball's built-in AI (its env takes ``opponent_difficulty``)."""
    render_width_kwarg: str | None = None
    """The env keyword that sets a drawn frame's width, if it has one."""
    traffic_kwarg: str | None = None
    """The env keyword that sets how many other vehicles share the road, if it has one (the traffic
    curriculum, ``TrainConfig.styles.traffic_vehicles``)."""
    teacher: str | None = None
    """``module:Class`` of a scripted player that follows the styles by rule, for ``lcmsp imitate``
    (:mod:`marl.imitation`): ``reset()`` at each episode's start, ``act(env)`` the action for the env's state."""
    teacher_version: int | None = None
    """The env version ``--policy teacher`` plays (None: the latest): one whose env does not alter its actions."""

    # ------------------------------------------------------------- versions and envs
    def check_version(self, version: int) -> int:
        """``version`` if it exists, else a ValueError naming the versions there are."""
        if int(version) not in self.versions:
            raise ValueError(f"{self.name} has no env version {version}; it has "
                             f"{', '.join(f'v{v}' for v in self.versions)}")
        return int(version)

    def make_env(self, version: int = 0, **kwargs: Any):
        """The scenario's ``ParallelEnv`` of ``version``; ``kwargs`` go to the env (``render_mode``, ``opponent``...)."""
        return self.env_factory(self.check_version(version), **kwargs)

    def env_kwargs(self, *, opponent: str | None = None, opponent_difficulty: float | None = None,
                   render: bool = False, render_width: int | None = None) -> dict[str, Any]:
        """The env keywords of an evaluation setting, leaving out those this scenario's env does not take.

        ``opponent``: ``builtin_ai`` or ``policy`` (both teams are agents), where :attr:`opponents` allows.
        """
        kwargs: dict[str, Any] = {}
        if opponent is not None and self.opponents:
            if opponent not in self.opponents:
                raise ValueError(f"{self.name}: opponent must be one of {', '.join(self.opponents)}, got {opponent!r}")
            kwargs["opponent"] = "agents" if opponent == "policy" else opponent
        if opponent_difficulty is not None and self.builtin_opponent:
            kwargs["opponent_difficulty"] = float(opponent_difficulty)
        if render:
            kwargs["render_mode"] = "rgb_array"
            if render_width is not None and self.render_width_kwarg:
                kwargs[self.render_width_kwarg] = int(render_width)
        return kwargs

    # ------------------------------------------------------------- reading episodes
    def stats(self, env: Any, team: str | None = None) -> dict:
        """The episode stats of ``team`` (default: the learner's) as plain JSON."""
        return self.stats_reader(env, team or self.learner_team)

    def mark(self, env: Any, team: str | None = None) -> Any:
        """Where ``team``'s stats stand now (the start of a segment, e.g. when an instruction arrives)."""
        if self.mark_reader is None:
            raise ValueError(f"{self.name} cannot measure part of an episode (it gives no mark_reader)")
        return self.mark_reader(env, team or self.learner_team)

    def stats_since(self, env: Any, mark: Any, team: str | None = None) -> dict:
        """The stats of the steps played since :meth:`mark` gave ``mark``."""
        if self.since_reader is None:
            raise ValueError(f"{self.name} cannot measure part of an episode (it gives no since_reader)")
        return self.since_reader(env, team or self.learner_team, mark)

    def metrics(self, stats: Mapping[str, Any]) -> dict[str, float]:
        """An episode's stats as named numbers (booleans as 0/1)."""
        return self.metrics_reader(stats)

    def indicator(self, param: str) -> Indicator:
        """The indicator of one style parameter; an unknown name raises, naming the known ones."""
        self.spec.param(param)
        return self.indicators[param]

    @property
    def has_criteria(self) -> bool:
        """Whether episodes can be judged against a target (Table 10)."""
        return self.criteria is not None

    def judge(self, target: Mapping[str, float], stats: Mapping[str, Any]) -> dict[str, bool]:
        """Each targeted meta-behaviour's verdict on one episode (highway's include the no-collision precondition)."""
        if self.criteria is None:
            raise ValueError(f"{self.name} has no success criteria (paper D.1 judges it by in-game metrics)")
        if not target:
            raise ValueError("an empty target asks for nothing, so there is nothing to judge")
        verdicts = self.criteria(target, stats)
        if not verdicts:
            raise ValueError(f"target {dict(target)} switches nothing on, so there is nothing to judge")
        return verdicts

    def succeeded(self, target: Mapping[str, float], stats: Mapping[str, Any]) -> bool:
        """D.1: every targeted meta-behaviour met its criterion, and the precondition holds."""
        verdicts = self.judge(target, stats)
        if self.precondition is not None and not self.precondition(stats):
            return False
        return all(verdicts.values())

    def meets(self, param: str, value: float, stats: Mapping[str, Any]) -> bool:
        """Whether one setting of one parameter met its criterion."""
        return bool(self.judge({param: value}, stats)[param])

    def __reduce__(self):
        return (_restore, (type(self), {f.name: getattr(self, f.name) for f in fields(self)}))


_SCENARIOS: dict[str, Scenario] = {}


def _restore(cls: type, values: dict) -> Scenario:
    known = _SCENARIOS.get(values["name"])
    return known if known is not None else register_scenario(cls(**values))


def register_scenario(scenario: Scenario, replace: bool = False) -> Scenario:
    """Add a scenario to the registry (and its style spec to ``envs.styles.SPECS``); returns it."""
    if scenario.name in _SCENARIOS and not replace:
        raise ValueError(f"a scenario named {scenario.name!r} is registered already; pass replace=True to replace it")
    if scenario.spec.scenario != scenario.name:
        raise ValueError(f"scenario {scenario.name!r} has the style spec of {scenario.spec.scenario!r}")
    missing = [p.name for p in scenario.spec.params if p.name not in scenario.indicators]
    if missing:
        raise ValueError(f"scenario {scenario.name!r} gives no indicator for {', '.join(missing)}")
    if not scenario.versions:
        raise ValueError(f"scenario {scenario.name!r} has no env version")
    _SCENARIOS[scenario.name] = scenario
    SPECS[scenario.name] = scenario.spec
    return scenario


def unregister_scenario(name: str) -> None:
    """Remove a registered scenario (tests that register their own use this to clean up)."""
    _SCENARIOS.pop(name, None)
    SPECS.pop(name, None)


def get_scenario(name: str | Scenario) -> Scenario:
    """The scenario of a CLI name (a Scenario is returned as is); a ValueError names the known ones."""
    if isinstance(name, Scenario):
        return name
    try:
        return _SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of {', '.join(_SCENARIOS)}") from None


def scenario_names(predicate: Callable[[Scenario], bool] | None = None) -> tuple[str, ...]:
    """The registered scenarios' names, in registration order, optionally those ``predicate`` accepts."""
    return tuple(name for name, s in _SCENARIOS.items() if predicate is None or predicate(s))


def scenarios() -> tuple[Scenario, ...]:
    return tuple(_SCENARIOS.values())


# --------------------------------------------------------------------- readers of the built-in envs
def _highway_env(version: int, **kwargs: Any):
    from envs.highway.parallel import HighwayParallelEnv

    if version == 5:
        from envs.highway.style_env_v5 import HighwayStyleEnvV5 as env_class
    elif version == 4:
        from envs.highway.style_env_v4 import HighwayStyleEnvV4 as env_class
    elif version == 3:
        from envs.highway.style_env_v3 import HighwayStyleEnvV3 as env_class
    elif version == 2:
        from envs.highway.style_env_v2 import HighwayStyleEnvV2 as env_class
    elif version == 1:
        from envs.highway.style_env_v1 import HighwayStyleEnvV1 as env_class
    else:
        from envs.highway.style_env import HighwayStyleEnv as env_class
    return HighwayParallelEnv(env_class(**kwargs))


def _highway_stats(env: Any, team: str) -> dict:
    return env.team_stats(team).as_dict()


def _highway_mark(env: Any, team: str) -> int:
    return env.team_stats(team).steps


def _highway_since(env: Any, team: str, mark: int) -> dict:
    return env.team_stats(team, since=mark).as_dict()


def _highway_metrics(stats: Mapping[str, Any]) -> dict[str, float]:
    return {name: float(value) for name, value in stats.items()}


def _highway_criteria(target: Mapping[str, float], stats: Mapping[str, Any]) -> dict[str, bool]:
    from envs.highway.metrics import EpisodeMetrics, evaluate_success

    return evaluate_success(EpisodeMetrics(**stats), target)


def _no_crash(stats: Mapping[str, Any]) -> bool:
    return not stats["crashed"]


def football_env_factory(module_pattern: str) -> EnvFactory:
    """A factory building ``module_pattern.format(version)``'s ``parallel_env`` (a GRF scenario module)."""
    return _FootballFactory(module_pattern)


@dataclass(frozen=True)
class _FootballFactory:
    module_pattern: str

    def module(self, version: int):
        return importlib.import_module(self.module_pattern.format(int(version)))

    def __call__(self, version: int, **kwargs: Any):
        return self.module(version).parallel_env(**kwargs)


def football_stats(env: Any, team: str) -> dict:
    """A football team's :class:`~envs.football.metrics.TeamStats` as JSON."""
    return env.team_stats(team).to_json()


def football_mark(env: Any, team: str):
    return env.team_stats(team).copy()


def football_since(env: Any, team: str, mark: Any) -> dict:
    return env.team_stats(team).since(mark).to_json()


def football_metrics(stats: Mapping[str, Any]) -> dict[str, float]:
    from envs.football.metrics import TeamStats

    return TeamStats(**stats).metrics()


def football_criteria(target: Mapping[str, float], stats: Mapping[str, Any]) -> dict[str, bool]:
    from envs.football.metrics import TeamStats
    from envs.football.success import episode_succeeded

    return episode_succeeded(target, TeamStats(**stats))


# --------------------------------------------------------------------- the built-in scenarios
_PERCENT = 100.0
TACTICS: tuple[str, ...] = (
    "positive_attack", "all_out_attack", "balanced_play", "counter_attack", "park_the_bus", "tiki_taka",
)
"""The 5v5 tactics of the paper's Figure 5."""


def _option(metric: str, label: str, unit: str = "", scale: float = 1.0) -> Indicator:
    """A Bool option of a small football scenario: shown by its metric, controlled by its criterion (half met)."""
    return Indicator(metric, label, unit, scale, +1, 0.5, MEETS)


_SMALL_SHARED = {
    "shot_goal_area": _option("goal_area_shots", "goal-area shots"),
    "shot_penalty_area": _option("penalty_area_shots", "penalty-area shots"),
    "move_run": _option("run_ratio", "run ratio", "%", _PERCENT),
    "move_dribble": _option("dribble_ratio", "dribble ratio", "%", _PERCENT),
}
FOOTBALL_FIELDS: Mapping[str, Any] = MappingProxyType({
    "stats_reader": football_stats, "mark_reader": football_mark, "since_reader": football_since,
    "metrics_reader": football_metrics, "subject": "players in a football match", "builtin_opponent": True,
    "render_width_kwarg": "render_width",
})
"""The ``Scenario`` fields every GRF scenario shares (its env is a ``FootballStyleEnv``); ``**`` them in."""

HIGHWAY_SCENARIO = register_scenario(Scenario(
    name="highway", spec=HIGHWAY, versions=(0, 1, 2, 3, 4, 5), env_factory=_highway_env, learner_team="ego", n_actions=5,
    # Table 3. The needed gaps come from envs/highway/metrics.py's Table 10 ranges: speed high starts at
    # 27.5 m/s and low ends at 22.5; TTC 8.5 against 7.5 s; lane changes 6 against 1.5 per minute; a lane
    # group's criterion share (0.5 for one lane, 0.75 for the two middle ones) less its share of the road.
    indicators={
        "speed": Indicator("average_speed_mps", "speed value", "m/s", needed=5.0),
        "ttc": Indicator("average_ttc_s", "TTC value", "s", needed=1.0),
        # Completed changes, the Change Lane criterion; Table 3 counts commands.
        "change_lane": Indicator("lane_changes_per_min", "lane changes per minute", "/min", needed=4.5),
        "lane_left": Indicator("share_left", "in left lane ratio", "%", _PERCENT, needed=0.25),
        "lane_middle": Indicator("share_middle", "in middle lanes ratio", "%", _PERCENT, needed=0.25),
        "lane_right": Indicator("share_right", "in right lane ratio", "%", _PERCENT, needed=0.25),
    },
    teacher="envs.highway.driver:StyleDriver",
    teacher_version=2,  # v3's to v5's shield would filter the driver's actions; v2 measures the driver alone
    adapter="one_agent", stats_reader=_highway_stats, mark_reader=_highway_mark, since_reader=_highway_since,
    metrics_reader=_highway_metrics, criteria=_highway_criteria, precondition=_no_crash,
    description=(
        "The policy drives one car on a straight four-lane motorway, all lanes in the same direction, "
        "among about fifty other vehicles that drive on their own. Ten times a second it picks a "
        "driving action: move one lane left, keep going, move one lane right, speed up or slow down. "
        "A drive lasts 40 seconds and ends at once if the car crashes."
    ),
    subject="a car on a multi-lane highway",
    combination_sets={"set-1": ("speed", "change_lane"), "set-2": ("speed", "lane_preference"),
                      "set-3": ("ttc", "lane_preference")},
    train_defaults={"ppo.learning_rate": 1e-4, "ppo.gamma": 0.995, "ppo.entropy_coef": 0.05,
                    "ppo.max_grad_norm": 30.0, "rollout.trajectory_length": 64, "rollout.batch_size": 15_000},
    demo=DemoSetup(("normal-004", "normal-007", "normal-010"), ("average_speed_mps", "crashed")),
    max_steps=400, traffic_kwarg="vehicles_count",
))

SINGLE_PLAYER_SCENARIO = register_scenario(Scenario(
    name="grf-single-player", spec=GRF_SINGLE_PLAYER, versions=(0, 1, 2, 3, 4),
    env_factory=football_env_factory("envs.football.grf_single_player_v{}"), learner_team="team_0", n_actions=19,
    indicators={
        **{f"area_x_{a}": _option("mean_x", "mean x") for a in ("front", "middle", "back")},
        **{f"area_y_{a}": _option("mean_y", "mean y") for a in ("left", "centre", "right")},
        **_SMALL_SHARED,
    },
    **FOOTBALL_FIELDS, criteria=football_criteria,
    description=(
        "The policy plays Google Research Football, in a drill where our side has a single outfield player "
        "against an opposing side that acts on its own. The ball starts somewhere random on the pitch with "
        "our player near it. A drill lasts at most 400 steps (40 seconds of play) and stops when a goal is scored."
    ),
    combination_sets={"navigate": ("area_x", "area_y", "move_type"), "shot": ("shot_type", "move_type")},
    # Move type, a wing, the centre and both ends of the pitch: the shipped v1 policy met all four in 2 of 2
    # episodes each (docs/results.md, "The demo"); the v0 policy it replaced never dropped back.
    demo=DemoSetup(("normal-031", "normal-016", "normal-028", "normal-034"), ("goals", "shots", "mean_x", "mean_y")),
    max_steps=400,
    teacher="envs.football.teacher:StylePlayer",
))

TWO_PLAYER_SCENARIO = register_scenario(Scenario(
    name="grf-two-player", spec=GRF_TWO_PLAYER, versions=(0, 1, 2, 3, 4),
    env_factory=football_env_factory("envs.football.grf_two_player_v{}"), learner_team="team_0", n_actions=19,
    indicators={
        "hold_ball": _option("hold_ball", "hold-ball ratio", "%", _PERCENT),
        "pass": _option("passes", "completed passes"),
        **{f"formation_{k}": _option("mean_x", "team mean x") for k in ("retreat", "balanced", "press")},
        **_SMALL_SHARED,
    },
    **FOOTBALL_FIELDS, criteria=football_criteria,
    description=(
        "The policy plays Google Research Football, in a drill where our side has two outfield players "
        "against an opposing side that acts on its own. The ball starts somewhere random on the pitch with "
        "one of our players near it. A drill lasts at most 400 steps (40 seconds of play) and stops when a "
        "goal is scored."
    ),
    combination_sets={"ball-control": ("formation_type", "pass", "hold_ball"), "shot": ("shot_type", "move_type")},
    demo=DemoSetup(("normal-025", "normal-010", "normal-043", "normal-019"),
                   ("goals", "shots", "passes", "hold_ball", "mean_x")),
    max_steps=400,
    teacher="envs.football.teacher:TeamStylePlayer",
))

# Table 12 / Figure 13, with its directions; lose_goal weights the penalty for a goal conceded, so it lowers
# goals conceded. 5v5 has no criteria, so any difference in the paper's direction counts (needed 0).
FIVE_V_FIVE_SCENARIO = register_scenario(Scenario(
    name="grf-5v5", spec=GRF_5V5, versions=(0, 1, 2, 3), env_factory=football_env_factory("envs.football.grf_5v5_v{}"),
    learner_team="team_0", n_actions=19,
    indicators={
        "win": Indicator("win", "win rate"),
        "goal": Indicator("score", "goals scored"),
        "lose_goal": Indicator("goals_conceded", "goals conceded", direction=-1),
        "hold_ball": Indicator("hold_ball", "hold-ball ratio"),
        "get_possession": Indicator("possession_won", "possession won"),
        "formation": Indicator("formation", "formation"),
        "spacing": Indicator("spacing", "spacing"),
        "pass": Indicator("passes", "passes"),
        "shot_goal_area": Indicator("goal_area_shots", "goal-area shots"),
        "shot_penalty_area": Indicator("penalty_area_shots", "penalty-area shots"),
        "move_run": Indicator("run_ratio", "run ratio"),
        "move_dribble": Indicator("dribble_ratio", "dribble ratio"),
        "move_sprint": Indicator("sprint_ratio", "sprint ratio"),
    },
    **FOOTBALL_FIELDS,
    description=(
        "The policy plays a whole five-a-side match of Google Research Football: each team has a goalkeeper "
        "and four outfield players, and the normal laws apply (offside, throw-ins, corners, fouls and cards). "
        "The policy moves our four outfield players; our goalkeeper is handled by something else. "
        "A match runs for 3000 steps."
    ),
    tactics=TACTICS, opponents=("builtin_ai", "policy"), self_play=True, max_steps=3000,
    teacher="envs.football.teacher:SquadTeacher",
))

BUILTIN = MappingProxyType({s.name: s for s in (HIGHWAY_SCENARIO, SINGLE_PLAYER_SCENARIO, TWO_PLAYER_SCENARIO,
                                                 FIVE_V_FIVE_SCENARIO)})
"""The four scenarios of the paper."""
