"""Style specifications: a scenario's style parameters as data.

A *style* is a vector of style parameters, one per parameter of the scenario's
:class:`StyleSpec`. Each parameter weights the shaped reward of one
meta-behaviour (paper section 4.1, Table 5):

* ``FLOAT`` parameters take any value in [0, 1];
* ``BOOL`` parameters take 0 or 1. Every Bool parameter belongs to exactly one
  :class:`OptionGroup` (shot type, move type, lane preference, ...). A group with
  a single option is a plain on/off preference (two-player "hold ball").

The specification is the single source from which environments weight their
rewards, DTP builds its prompts and TALAR builds its classification heads, so
its ``version`` is bumped whenever a parameter is added, removed or changes
meaning.

The *neutral* style is what "no preference" maps to: Float parameters at 0.5 and
every Bool option off (paper appendix D.2 uses the same convention for
unspecified parameters).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np

FLOAT_NEUTRAL = 0.5


class StyleKind(str, enum.Enum):
    """How a style parameter is valued."""

    FLOAT = "float"
    BOOL = "bool"


@dataclass(frozen=True)
class StyleParam:
    """One style parameter.

    ``low`` and ``high`` say in words what the extremes mean for a Float
    parameter (0 and 1); for a Bool parameter ``high`` says what switching it on
    asks for and ``low`` is empty.
    """

    name: str
    kind: StyleKind
    meta_behaviour: str
    description: str
    low: str = ""
    high: str = ""


@dataclass(frozen=True)
class OptionGroup:
    """Related Bool parameters answered together, such as the shot types.

    ``exclusive`` groups hold at most one active option in a generated style
    (a target area); non-exclusive groups draw every option on its own.
    """

    name: str
    meta_behaviour: str
    description: str
    options: tuple[str, ...]
    option_labels: tuple[str, ...]
    exclusive: bool = True

    def __post_init__(self) -> None:
        if len(self.options) != len(self.option_labels):
            raise ValueError(f"option group {self.name!r}: {len(self.options)} options but {len(self.option_labels)} labels")


@dataclass(frozen=True)
class StyleSpec:
    """All style parameters of one scenario, in vector order."""

    scenario: str
    version: int
    params: tuple[StyleParam, ...]
    groups: tuple[OptionGroup, ...] = ()
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = {p.name: i for i, p in enumerate(self.params)}
        if len(index) != len(self.params):
            raise ValueError(f"style spec {self.scenario!r}: duplicate parameter names")
        grouped = [name for group in self.groups for name in group.options]
        for name in grouped:
            if name not in index or self.params[index[name]].kind is not StyleKind.BOOL:
                raise ValueError(f"style spec {self.scenario!r}: group option {name!r} is not a Bool parameter")
        bools = {p.name for p in self.params if p.kind is StyleKind.BOOL}
        if sorted(grouped) != sorted(bools):
            raise ValueError(f"style spec {self.scenario!r}: every Bool parameter must be in exactly one option group")
        object.__setattr__(self, "_index", index)

    # ----------------------------------------------------------------- layout
    @property
    def dim(self) -> int:
        return len(self.params)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def float_params(self) -> tuple[StyleParam, ...]:
        return tuple(p for p in self.params if p.kind is StyleKind.FLOAT)

    def index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(
                f"unknown style parameter {name!r} for scenario {self.scenario!r}; known: {', '.join(self.names)}"
            ) from None

    def param(self, name: str) -> StyleParam:
        return self.params[self.index(name)]

    def group_of(self, name: str) -> OptionGroup:
        for group in self.groups:
            if name in group.options:
                return group
        raise ValueError(f"style parameter {name!r} of scenario {self.scenario!r} is not in an option group")

    def neutral(self) -> np.ndarray:
        """The no-preference style: Float 0.5, Bool 0."""
        return np.array([FLOAT_NEUTRAL if p.kind is StyleKind.FLOAT else 0.0 for p in self.params], dtype=np.float32)

    # ------------------------------------------------------------- validation
    def validate(self, vector: Sequence[float] | np.ndarray) -> np.ndarray:
        """Return ``vector`` as a float32 array, or raise ``ValueError`` naming the bad parameter."""
        values = np.asarray(vector, dtype=np.float64).reshape(-1) if not isinstance(vector, str) else None
        if values is None or values.shape[0] != self.dim:
            got = "a string" if values is None else f"{values.shape[0]} values"
            raise ValueError(
                f"a {self.scenario} style has {self.dim} values ({', '.join(self.names)}), got {got}"
            )
        for param, value in zip(self.params, values):
            self._check_value(param, float(value))
        return values.astype(np.float32)

    def _check_value(self, param: StyleParam, value: float) -> None:
        if math.isnan(value):
            raise ValueError(f"style parameter {param.name!r} is NaN; give a number")
        if param.kind is StyleKind.FLOAT and not 0.0 <= value <= 1.0:
            raise ValueError(f"style parameter {param.name!r} = {value} is outside [0, 1]")
        if param.kind is StyleKind.BOOL and value not in (0.0, 1.0):
            raise ValueError(f"style parameter {param.name!r} = {value} must be 0 or 1 (Bool)")

    # ------------------------------------------------------------ conversion
    def to_vector(self, values: Mapping[str, float], fill_neutral: bool = False) -> np.ndarray:
        """A named dict as a vector; missing names are an error unless ``fill_neutral``."""
        vector = self.neutral().astype(np.float64)
        unknown = [name for name in values if name not in self._index]
        if unknown:
            self.index(unknown[0])  # raises with the list of known names
        missing = [name for name in self.names if name not in values]
        if missing and not fill_neutral:
            raise ValueError(
                f"style for {self.scenario!r} is missing {', '.join(missing)}; give every parameter or use fill_neutral=True"
            )
        for name, value in values.items():
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"style parameter {name!r} = {value!r} is not a number") from None
            vector[self._index[name]] = number
        return self.validate(vector)

    def to_dict(self, vector: Sequence[float] | np.ndarray) -> dict[str, float]:
        return dict(zip(self.names, (float(v) for v in self.validate(vector))))

    def coerce(self, style: Mapping[str, float] | Sequence[float] | np.ndarray) -> np.ndarray:
        """Accept a named dict (missing names neutral) or a full vector."""
        if isinstance(style, Mapping):
            return self.to_vector(style, fill_neutral=True)
        return self.validate(style)


class StyleGenerator:
    """Draws a random style per episode from a seeded RNG (paper section 4.2).

    Float parameters are uniform on [0, 1]. An exclusive option group is off
    with probability 1 / (n + 1) and otherwise has one option, chosen
    uniformly, switched on; a non-exclusive group switches each option on with
    probability 0.5.
    """

    def __init__(self, spec: StyleSpec, seed: int | np.random.Generator | None = None) -> None:
        self.spec = spec
        self._rng = np.random.default_rng(seed)
        self._float_idx = np.array([spec.index(p.name) for p in spec.float_params], dtype=np.int64)
        self._groups = [np.array([spec.index(n) for n in g.options], dtype=np.int64) for g in spec.groups]
        self._exclusive = [g.exclusive for g in spec.groups]

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    @property
    def rng(self) -> np.random.Generator:
        return self._rng

    def sample(self) -> np.ndarray:
        style = np.zeros(self.spec.dim, dtype=np.float32)
        style[self._float_idx] = self._rng.random(len(self._float_idx))
        for options, exclusive in zip(self._groups, self._exclusive):
            if exclusive:
                choice = int(self._rng.integers(len(options) + 1))
                if choice < len(options):
                    style[options[choice]] = 1.0
            else:
                style[options] = (self._rng.random(len(options)) < 0.5).astype(np.float32)
        return style

    def sample_eval_like(self) -> np.ndarray:
        """A style as evaluation asks for them: every Float at 0, 0.5 or 1, each exclusive group with one
        option on or none (uniformly), each option of a non-exclusive group on with probability 0.5."""
        style = self.sample()
        style[self._float_idx] = self._rng.integers(0, 3, len(self._float_idx)) / 2.0
        return style


# --------------------------------------------------------------------------
# The scenarios' specifications (paper Table 5).
# --------------------------------------------------------------------------

def _float(name: str, meta: str, description: str, low: str, high: str) -> StyleParam:
    return StyleParam(name, StyleKind.FLOAT, meta, description, low, high)


def _bools(group: OptionGroup, descriptions: Iterable[str]) -> tuple[StyleParam, ...]:
    return tuple(
        StyleParam(name, StyleKind.BOOL, group.meta_behaviour, text, "", label)
        for name, label, text in zip(group.options, group.option_labels, descriptions)
    )


_LANE = OptionGroup(
    "lane_preference", "Lane preference", "which lanes the car should keep to",
    ("lane_left", "lane_middle", "lane_right"), ("left lane", "two middle lanes", "right lane"),
)
HIGHWAY = StyleSpec(
    scenario="highway",
    version=1,
    params=(
        _float("speed", "Speed", "how fast the car drives", "drive at the slowest allowed speed", "drive at the top speed"),
        _float("ttc", "Time to Collision", "how much time gap to keep to the vehicle ahead",
               "no concern for the gap ahead", "keep a long time to collision"),
        _float("change_lane", "Change Lane", "how often the car changes lanes",
               "never change lanes", "change lanes as often as possible"),
        *_bools(_LANE, ("stay in the leftmost lane", "stay in the two middle lanes", "stay in the rightmost lane")),
    ),
    groups=(_LANE,),
)

_AREA_X = OptionGroup(
    "area_x", "Area X", "which third of the pitch, along its length, to play in",
    ("area_x_front", "area_x_middle", "area_x_back"), ("front third", "middle third", "back third"),
)
_AREA_Y = OptionGroup(
    "area_y", "Area Y", "which channel of the pitch, across its width, to play in",
    ("area_y_left", "area_y_centre", "area_y_right"), ("left wing", "centre", "right wing"),
)
_SHOT = OptionGroup(
    "shot_type", "Shot Type", "where shots are taken from",
    ("shot_goal_area", "shot_penalty_area"), ("inside the goal area", "from the penalty area, outside the goal area"),
)
_MOVE_2 = OptionGroup(
    "move_type", "Move Type", "how the ball carrier moves with the ball",
    ("move_run", "move_dribble"), ("run with the ball", "dribble with close control"),
)
_MOVE_3 = OptionGroup(
    "move_type", "Move Type", "how the ball carrier moves with the ball",
    ("move_run", "move_dribble", "move_sprint"),
    ("run at moderate speed", "dribble with close control", "sprint"),
    exclusive=False,
)
_SHOT_5V5 = OptionGroup(
    _SHOT.name, _SHOT.meta_behaviour, _SHOT.description, _SHOT.options, _SHOT.option_labels, exclusive=False,
)
_HOLD = OptionGroup("hold_ball", "Hold Ball", "keep the ball at one player's feet", ("hold_ball",), ("hold the ball",))
_PASS = OptionGroup("pass", "Pass", "move the ball by completed passes", ("pass",), ("pass the ball",))
_FORMATION = OptionGroup(
    "formation_type", "Formation Type", "where the team as a whole stands along the pitch",
    ("formation_retreat", "formation_balanced", "formation_press"), ("retreat deep", "balanced", "press high"),
)

_SHOT_TEXTS = ("shoot from inside the goal area (close range)", "shoot from the penalty area outside the goal area (longer range)")
_MOVE2_TEXTS = ("carry the ball by running", "carry the ball by dribbling")

GRF_SINGLE_PLAYER = StyleSpec(
    scenario="grf-single-player",
    version=1,
    params=(
        *_bools(_AREA_X, ("stay in the attacking third", "stay in the middle third", "stay in the defensive third")),
        *_bools(_AREA_Y, ("stay on the left wing", "stay in the central channel", "stay on the right wing")),
        *_bools(_SHOT, _SHOT_TEXTS),
        *_bools(_MOVE_2, _MOVE2_TEXTS),
    ),
    groups=(_AREA_X, _AREA_Y, _SHOT, _MOVE_2),
)

GRF_TWO_PLAYER = StyleSpec(
    scenario="grf-two-player",
    version=1,
    params=(
        *_bools(_HOLD, ("one player keeps the ball for long spells",)),
        *_bools(_PASS, ("the players complete many passes",)),
        *_bools(_FORMATION, ("the team drops back towards its own goal", "the team stays around midfield",
                             "the team pushes up towards the opponent's goal")),
        *_bools(_SHOT, _SHOT_TEXTS),
        *_bools(_MOVE_2, _MOVE2_TEXTS),
    ),
    groups=(_HOLD, _PASS, _FORMATION, _SHOT, _MOVE_2),
)

GRF_5V5 = StyleSpec(
    scenario="grf-5v5",
    version=1,
    params=(
        _float("win", "Win", "how much the team cares about the match result", "no concern for winning", "must win"),
        _float("goal", "Goal", "how much the team wants to score", "no concern for scoring", "score at every chance"),
        _float("lose_goal", "Lose Goal", "how much the team fears conceding",
               "no concern for conceding", "concede nothing"),
        _float("hold_ball", "Hold Ball", "how long the team keeps the ball",
               "no interest in keeping the ball", "keep the ball as long as possible"),
        _float("get_possession", "Get Possession", "how hard the team works to win the ball back",
               "no effort to win the ball back", "win the ball back at all costs"),
        _float("formation", "Formation", "how high up the pitch the team stands",
               "sit deep near its own goal", "push up near the opponent's goal"),
        _float("spacing", "Spacing", "how far apart the players stand", "stay compact", "spread out wide"),
        _float("pass", "Pass", "how much the team moves the ball by passing",
               "decide case by case", "pass at every chance"),
        *_bools(_SHOT_5V5, _SHOT_TEXTS),
        *_bools(_MOVE_3, ("carry the ball at moderate speed", "carry the ball with close control",
                          "carry the ball at a sprint")),
    ),
    groups=(_SHOT_5V5, _MOVE_3),
)

SPECS: dict[str, StyleSpec] = {spec.scenario: spec for spec in (HIGHWAY, GRF_SINGLE_PLAYER, GRF_TWO_PLAYER, GRF_5V5)}


def get_spec(scenario: str) -> StyleSpec:
    """The style specification of a scenario by its CLI name (``highway``, ``grf-5v5``, ...)."""
    try:
        return SPECS[scenario]
    except KeyError:
        raise ValueError(f"unknown scenario {scenario!r}; choose one of {', '.join(SPECS)}") from None
