"""The adaptive share of training styles: settings whose own criterion lags are drawn more often.

A *setting* is one style parameter at one evaluation value: a Float at 0, 0.5 or 1, a Bool
option on (the rest of its group off). :class:`LagTracker` keeps, per setting, an exponential
moving average of how often training episodes played at it met the setting's own Table 10
criterion (:func:`setting_met`); a setting's weight is its failure rate plus a floor, so
settings the policy already follows are still drawn now and then. Workers draw a share
(``styles.adaptive_share``) of new episodes with :func:`lagging_style`: a setting by weight,
the other parameters as the env's uniform generator draws them.

Only scenarios with criteria (``Scenario.has_criteria``) have lags: highway and the single- and
two-player scenarios (5v5 is judged by in-game metrics, paper D.1).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from envs.scenarios import get_scenario, scenario_names
from envs.styles import StyleGenerator, StyleKind, StyleSpec, get_spec

FLOAT_VALUES = (0.0, 0.5, 1.0)
_MATCH = 0.05  # a Float within this of a value was played at that value


def settings(spec: StyleSpec) -> list[tuple[str, float]]:
    """Every (parameter, value) setting of a spec, in spec order."""
    out = []
    for param in spec.params:
        values = FLOAT_VALUES if param.kind is StyleKind.FLOAT else (1.0,)
        out += [(param.name, value) for value in values]
    return out


def setting_key(param: str, value: float) -> str:
    return f"{param}={value:g}"


def setting_met(scenario: str, param: str, value: float, record: Mapping[str, Any]) -> bool:
    """Whether an episode ``record`` (the scenario's episode stats as JSON) met the criterion of ``param`` at
    ``value``."""
    found = get_scenario(scenario)
    if not found.has_criteria:
        raise ValueError(f"{scenario} has no success criteria to find lagging settings by; choose one of "
                         f"{', '.join(scenario_names(lambda s: s.has_criteria))}")
    return found.meets(param, value, record)


def played_settings(spec: StyleSpec, style: np.ndarray) -> list[tuple[str, float]]:
    """The settings an episode's style played: Floats near an evaluation value, Bool options on."""
    out = []
    for param in spec.params:
        value = float(style[spec.index(param.name)])
        if param.kind is StyleKind.BOOL:
            if value == 1.0:
                out.append((param.name, 1.0))
            continue
        near = [v for v in FLOAT_VALUES if abs(value - v) <= _MATCH]
        if near:
            out.append((param.name, near[0]))
    return out


class LagTracker:
    """Moving averages of each setting's success in training episodes, and the sampling weights from them."""

    def __init__(self, scenario: str, decay: float = 0.05, floor: float = 0.05) -> None:
        if not get_scenario(scenario).has_criteria:
            raise ValueError(f"styles.adaptive_share needs success criteria; {scenario} has none "
                             f"(adaptive sampling works for {', '.join(scenario_names(lambda s: s.has_criteria))})")
        self.scenario, self.spec = scenario, get_spec(scenario)
        self.decay, self.floor = decay, floor
        self.success = {setting_key(*s): 0.0 for s in settings(self.spec)}
        self.episodes = dict.fromkeys(self.success, 0)
        """Setting -> training episodes played at it so far."""

    def record(self, style: np.ndarray, record: Mapping[str, Any]) -> None:
        """Fold one finished episode (its style and the env's episode record) into the averages."""
        for param, value in played_settings(self.spec, style):
            key = setting_key(param, value)
            met = float(setting_met(self.scenario, param, value, record))
            self.success[key] += self.decay * (met - self.success[key])
            self.episodes[key] += 1

    def weights(self) -> dict[str, float]:
        """Setting -> probability of being drawn, proportional to its failure rate plus the floor."""
        raw = {key: 1.0 - rate + self.floor for key, rate in self.success.items()}
        total = sum(raw.values())
        return {key: value / total for key, value in raw.items()}

    def state_dict(self) -> dict:
        return {"success": dict(self.success), "episodes": dict(self.episodes)}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.success.update(state["success"])
        self.episodes.update(state["episodes"])


def lagging_style(spec: StyleSpec, generator: StyleGenerator, weights: Mapping[str, float]) -> np.ndarray:
    """A style with one setting drawn by ``weights``, the other parameters by ``generator``."""
    keys = list(weights)
    probabilities = np.array([weights[k] for k in keys], dtype=np.float64)
    key = keys[int(generator.rng.choice(len(keys), p=probabilities / probabilities.sum()))]
    name, value = key.split("=")
    style = generator.sample()
    param = spec.param(name)
    if param.kind is StyleKind.BOOL:
        for option in spec.group_of(name).options:
            style[spec.index(option)] = 0.0
    style[spec.index(name)] = float(value)
    return spec.validate(style)
