"""The console page's messages to the server, validated into commands.

Every message is one JSON object with a ``type``:

* ``{"type": "instruct", "team": "team_0", "text": "..."}``: translate and apply an instruction;
* ``{"type": "style", "team": "team_0", "values": {"move_run": 1, "speed": 0.8}}``: set some
  parameters by hand (the rest keep their value; switching on an option of an exclusive
  group switches its other options off);
* ``{"type": "speed", "value": 2}``: play at that multiple of real time (``"max"``: unpaced);
* ``{"type": "pause", "paused": true}`` and ``{"type": "restart"}``.

:func:`parse_message` turns one into a command or raises :class:`MessageError`, whose text
the page shows as it is, so each says what was wrong in a sentence.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np

from envs.styles import StyleKind, StyleSpec

MAX_MESSAGE_CHARS = 8192
"""Longer messages are refused before they are parsed."""
MAX_INSTRUCTION_CHARS = 300
"""An instruction is a sentence or two; the dataset's longest is under 200 characters."""
SPEEDS: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
"""Multiples of real time (10 env steps a second) the speed control offers, besides ``"max"``."""
UNPACED = "max"


class MessageError(ValueError):
    """A message the console refuses; the text is shown on the page (under ``team``'s box when it names one)."""

    def __init__(self, message: str, team: str | None = None) -> None:
        super().__init__(message)
        self.team = team


@dataclass(frozen=True)
class Instruct:
    team: str
    text: str


@dataclass(frozen=True)
class SetStyle:
    team: str
    values: dict[str, float]


@dataclass(frozen=True)
class SetSpeed:
    speed: float | None
    """A multiple of real time; None plays as fast as the machine can."""


@dataclass(frozen=True)
class Pause:
    paused: bool


@dataclass(frozen=True)
class Restart:
    pass


Command = Union[Instruct, SetStyle, SetSpeed, Pause, Restart]
_TYPES = ("instruct", "style", "speed", "pause", "restart")


def parse_message(text: Any, spec: StyleSpec, teams: Sequence[str],
                  max_instruction_chars: int = MAX_INSTRUCTION_CHARS) -> Command:
    """The command ``text`` (one WebSocket text message) asks for; a :class:`MessageError` says why not."""
    if not isinstance(text, str):
        raise MessageError("messages must be JSON text, not binary")
    if len(text) > MAX_MESSAGE_CHARS:
        raise MessageError(f"the message is {len(text)} characters long; at most {MAX_MESSAGE_CHARS} are accepted")
    try:
        message = json.loads(text)
    except json.JSONDecodeError as error:
        raise MessageError(f"the message is not valid JSON ({error.msg})") from None
    if not isinstance(message, dict):
        raise MessageError("a message must be a JSON object with a \"type\"")
    kind = message.get("type")
    if kind not in _TYPES:
        raise MessageError(f"unknown message type {kind!r}; expected one of {', '.join(_TYPES)}")
    if kind in ("instruct", "style"):
        team = _team(message, teams)
        try:
            if kind == "instruct":
                return Instruct(team, _instruction(message.get("text"), max_instruction_chars))
            return SetStyle(team, _style_values(message.get("values"), spec))
        except MessageError as error:
            raise MessageError(str(error), team) from None
    if kind == "speed":
        return SetSpeed(parse_speed(message.get("value")))
    if kind == "pause":
        paused = message.get("paused")
        if not isinstance(paused, bool):
            raise MessageError("\"paused\" must be true or false")
        return Pause(paused)
    return Restart()


def _team(message: dict, teams: Sequence[str]) -> str:
    team = message.get("team")
    if team is None and len(teams) == 1:
        return teams[0]
    if team not in teams:
        raise MessageError(f"unknown team {team!r}; the controlled teams are {', '.join(teams)}")
    return team


def _instruction(text: Any, max_chars: int) -> str:
    if not isinstance(text, str):
        raise MessageError("the instruction must be text")
    text = " ".join(text.split())
    if not text:
        raise MessageError("the instruction is empty: type what the team should do")
    if len(text) > max_chars:
        raise MessageError(f"the instruction is {len(text)} characters long; at most {max_chars} are accepted")
    return text


def _style_values(values: Any, spec: StyleSpec) -> dict[str, float]:
    if not isinstance(values, dict) or not values:
        raise MessageError("\"values\" must be an object of style parameters, e.g. {\"speed\": 0.8}")
    checked: dict[str, float] = {}
    for name, value in values.items():
        if name not in spec.names:
            raise MessageError(f"unknown style parameter {name!r}; known: {', '.join(spec.names)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise MessageError(f"{name} must be a number, got {value!r}")
        param = spec.param(name)
        if param.kind is StyleKind.FLOAT and not 0.0 <= value <= 1.0:
            raise MessageError(f"{name} = {value} is outside [0, 1]")
        if param.kind is StyleKind.BOOL and value not in (0, 1):
            raise MessageError(f"{name} = {value} must be 0 or 1 (an option is off or on)")
        checked[name] = float(value)
    for group in spec.groups:
        switched_on = [name for name in group.options if checked.get(name) == 1.0]
        if group.exclusive and len(switched_on) > 1:
            raise MessageError(f"{group.name} takes one option at a time, got {', '.join(switched_on)}")
    return checked


def parse_speed(value: Any) -> float | None:
    """A speed of :data:`SPEEDS` or ``"max"`` (None: unpaced); a :class:`MessageError` otherwise."""
    if value == UNPACED:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) not in SPEEDS:
        choices = ", ".join(f"{s:g}" for s in SPEEDS)
        raise MessageError(f"speed must be one of {choices} or \"max\", got {value!r}")
    return float(value)


def merge_style(spec: StyleSpec, style: np.ndarray, values: dict[str, float]) -> np.ndarray:
    """``style`` with ``values`` set; an option switched on switches off the others of its exclusive group."""
    merged = spec.validate(style).copy()
    for name, value in values.items():
        if spec.param(name).kind is StyleKind.BOOL and value == 1.0:
            group = spec.group_of(name)
            if group.exclusive:
                for other in group.options:
                    merged[spec.index(other)] = 0.0
    for name, value in values.items():
        merged[spec.index(name)] = value
    return spec.validate(merged)
