"""The translator interface shared by DTP and TALAR.

A translator turns an instruction into a *degree table* and the degree table
into style parameters:

* a Float parameter has a degree 0-10 and maps to ``degree / 10``;
* an option group has an option index (0-based) or ``-1`` for no preference;
  an index maps to a one-hot over the group's Bool parameters, ``-1`` to all
  options off.

Degree-table keys are parameter names for Float parameters and group names for
option groups (``StyleSpec``). Missing entries take the neutral value (Float
0.5, options off) and are reported in ``Translation.warnings``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol

import numpy as np

from envs.styles import FLOAT_NEUTRAL, StyleSpec, get_spec

FLOAT_DEGREES = 10
NO_PREFERENCE = -1


@dataclass
class Translation:
    """What a translator made of one instruction."""

    scenario: str
    instruction: str
    style: np.ndarray
    degrees: dict[str, int]
    translator: str
    reasoning: str = ""
    warnings: list[str] = field(default_factory=list)

    def style_dict(self) -> dict[str, float]:
        return get_spec(self.scenario).to_dict(self.style)

    def to_json(self) -> dict:
        return {
            "scenario": self.scenario,
            "instruction": self.instruction,
            "translator": self.translator,
            "degrees": dict(self.degrees),
            # float32 styles printed as float64 carry noise (0.30000001...); 6 decimals give the same float32 back.
            "style": {name: round(value, 6) for name, value in self.style_dict().items()},
            "reasoning": self.reasoning,
            "warnings": list(self.warnings),
        }


class Translator(Protocol):
    """Anything that maps an instruction of a scenario to a :class:`Translation`."""

    name: str

    def translate(self, scenario: str, instruction: str) -> Translation: ...


def degree_keys(spec: StyleSpec) -> list[str]:
    """The keys of a complete degree table, in prompt order."""
    return [p.name for p in spec.float_params] + [g.name for g in spec.groups]


def neutral_degrees(spec: StyleSpec) -> dict[str, int]:
    table = {p.name: FLOAT_DEGREES // 2 for p in spec.float_params}
    table.update({g.name: NO_PREFERENCE for g in spec.groups})
    return table


def degrees_to_style(spec: StyleSpec, degrees: Mapping[str, int]) -> tuple[np.ndarray, list[str]]:
    """Map a (possibly partial, possibly out-of-range) degree table to a valid style.

    Returns the style vector and one warning per entry that was missing,
    unknown or clamped; never raises for a bad value.
    """
    warnings: list[str] = []
    style = spec.neutral().astype(np.float32)
    groups = {g.name: g for g in spec.groups}
    floats = {p.name for p in spec.float_params}
    for key in degrees:
        if key not in floats and key not in groups:
            warnings.append(f"ignored unknown style {key!r}")
    for name in floats:
        if name not in degrees:
            warnings.append(f"{name}: missing, set to neutral {FLOAT_NEUTRAL}")
            continue
        degree = int(degrees[name])
        if not 0 <= degree <= FLOAT_DEGREES:
            clamped = min(max(degree, 0), FLOAT_DEGREES)
            warnings.append(f"{name}: degree {degree} outside 0-{FLOAT_DEGREES}, clamped to {clamped}")
            degree = clamped
        style[spec.index(name)] = degree / FLOAT_DEGREES
    for name, group in groups.items():
        if name not in degrees:
            warnings.append(f"{name}: missing, set to no preference")
            continue
        option = int(degrees[name])
        if option == NO_PREFERENCE:
            continue
        if not 0 <= option < len(group.options):
            warnings.append(
                f"{name}: option {option} not in -1..{len(group.options) - 1}, set to no preference"
            )
            continue
        style[spec.index(group.options[option])] = 1.0
    return spec.validate(style), warnings


def style_to_degrees(spec: StyleSpec, style: np.ndarray) -> dict[str, int]:
    """The degree table closest to a style (the inverse of :func:`degrees_to_style`).

    A group with several active options (possible in non-exclusive groups)
    reports its first active option.
    """
    style = spec.validate(style)
    table = {p.name: int(round(float(style[spec.index(p.name)]) * FLOAT_DEGREES)) for p in spec.float_params}
    for group in spec.groups:
        active = [i for i, name in enumerate(group.options) if style[spec.index(name)] > 0.5]
        table[group.name] = active[0] if active else NO_PREFERENCE
    return table


TranslatorFactory = Callable[..., Translator]
"""``factory(**options)``: a translator built from the CLI's options (``scenario``, ``llm``, ...)."""

ENTRY_POINTS = "lcmsp.translators"
"""The entry-point group that installed packages name their translators in (``name = "module:factory"``).
This project's ``pyproject.toml`` names DTP and TALAR there."""

_TRANSLATORS: dict[str, TranslatorFactory] = {}


def register_translator(name: str, factory: TranslatorFactory, replace: bool = False) -> None:
    """Make a translator buildable by name (``make_translator``, ``--translator NAME``)."""
    if name in _TRANSLATORS and not replace:
        raise ValueError(f"a translator named {name!r} is registered already; pass replace=True to replace it")
    _TRANSLATORS[name] = factory


def translator_names() -> tuple[str, ...]:
    """The translators registered here and those installed packages name in :data:`ENTRY_POINTS`."""
    return tuple(dict.fromkeys([*_TRANSLATORS, *(entry.name for entry in _entry_points())]))


def make_translator(name: str, **options) -> Translator:
    """Build a translator by name; ``options`` are passed to its factory."""
    if name not in _TRANSLATORS:
        for entry in _entry_points():
            if entry.name == name:
                register_translator(name, entry.load())
                break
        else:
            raise ValueError(f"unknown translator {name!r}; choose one of {', '.join(translator_names())}")
    return _TRANSLATORS[name](**options)


def _entry_points():
    from importlib.metadata import entry_points

    return entry_points(group=ENTRY_POINTS)
