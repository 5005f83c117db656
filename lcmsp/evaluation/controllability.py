"""Controllability: does each style parameter move its own indicator, in the paper's direction, by enough?

For every style parameter of a scenario, episodes are played at each of its
settings (Float: 0, 0.5, 1; a Bool option: on, with the rest of its group
off, against the whole group off), every other parameter drawn per episode
by the training style generator, as Table 3 does. The parameter's own
indicator (``Scenario.indicators``) is read from each episode and the parameter
**responds** when both hold:

* the Spearman rank correlation between setting and indicator over episodes,
  signed by the paper's direction, has a bootstrap 95% interval above 0;
* the extreme settings' mean indicators differ, in that direction, by at
  least ``needed``: the gap the Table 10 criteria put between the extreme
  levels (highway), half of the episodes meeting the option's criterion
  (single- and two-player Bool options), or any difference (5v5, which has no
  criteria; D.1 judges it by in-game metrics).

The fraction of parameters that respond is the scenario's controllability
score (``benchmarks/controllability.py`` prints it as a RESULT line).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from envs import scenarios
from envs.scenarios import get_scenario
from envs.styles import StyleKind, StyleSpec, get_spec
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord
from lcmsp.evaluation.metrics import flat_metrics
from lcmsp.evaluation.style_eval import indicator_jobs

CONTROLLABILITY = "controllability"
MEETS = scenarios.MEETS
"""Indicator name of "the episode met this option's Table 10 criterion" (0 or 1)."""


@dataclass(frozen=True)
class Response:
    """How a style parameter should act on its indicator."""

    metric: str
    """Key of :func:`~lcmsp.evaluation.metrics.flat_metrics`, or :data:`MEETS`."""
    direction: int
    """+1: the indicator rises with the setting (the paper's direction); -1: it falls."""
    needed: float
    """Least difference between the extreme settings' means, in the direction, that counts."""


def response(scenario: str, param: str) -> Response:
    """The :class:`Response` of one parameter, from its scenario's indicator; unknown names raise."""
    indicator = get_scenario(scenario).indicator(param)
    return Response(indicator.controlled_metric, indicator.direction, indicator.needed)


def setting_style(spec: StyleSpec, drawn: np.ndarray, name: str, value: float) -> np.ndarray:
    """``drawn`` with ``name`` at ``value``; a Bool option's whole group is off first (on: only it)."""
    style = np.array(drawn, dtype=np.float32)
    param = spec.param(name)
    if param.kind is StyleKind.BOOL:
        for option in spec.group_of(name).options:
            style[spec.index(option)] = 0.0
    style[spec.index(name)] = value
    return spec.validate(style)


def controllability_jobs(scenario: str, episodes: int, seeds: Sequence[int], params: Sequence[str] | None = None,
                         first_index: int = 0) -> list[EpisodeJob]:
    """Every parameter at each of its settings, ``episodes`` per seed, the other parameters drawn at random."""
    for name in params or ():
        response(scenario, name)
    return indicator_jobs(scenario, episodes, seeds, params, first_index, study=CONTROLLABILITY,
                          set_value=setting_style)


def indicator_value(scenario: str, param: str, stats: Mapping[str, Any]) -> float:
    """One episode's indicator of ``param``."""
    metric = response(scenario, param).metric
    if metric == MEETS:
        return float(get_scenario(scenario).meets(param, 1.0, stats))
    return float(flat_metrics(scenario, stats)[metric])


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation (average ranks for ties); 0 when either side is constant."""
    from scipy.stats import rankdata

    rx, ry = rankdata(x), rankdata(y)
    sx, sy = rx.std(), ry.std()
    if sx == 0 or sy == 0:
        return 0.0
    return float(((rx - rx.mean()) * (ry - ry.mean())).mean() / (sx * sy))


def bootstrap_interval(x: np.ndarray, y: np.ndarray, samples: int = 2000, seed: int = 0,
                       level: float = 0.95) -> tuple[float, float]:
    """A percentile bootstrap interval of :func:`spearman`, resampling episodes with replacement."""
    rng = np.random.default_rng(seed)
    n = len(x)
    draws = np.array([spearman(x[i], y[i]) for i in (rng.integers(0, n, n) for _ in range(samples))])
    tail = (1.0 - level) / 2.0 * 100.0
    return float(np.percentile(draws, tail)), float(np.percentile(draws, 100.0 - tail))


@dataclass
class ParamResult:
    """One parameter's controllability."""

    scenario: str
    parameter: str
    indicator: str
    direction: int
    needed: float
    settings: dict[float, tuple[float, float, int]]
    """Setting -> (mean, std, episodes) of the indicator."""
    rho: float
    """Spearman correlation of setting and indicator, signed by ``direction``."""
    rho_low: float
    rho_high: float
    difference: float
    """Mean at the highest setting minus at the lowest, signed by ``direction``."""

    @property
    def responds(self) -> bool:
        return self.rho_low > 0.0 and self.difference >= self.needed and self.difference > 0.0

    def row(self) -> dict[str, Any]:
        out: dict[str, Any] = {"scenario": self.scenario, "parameter": self.parameter, "indicator": self.indicator,
                               "direction": "rises" if self.direction > 0 else "falls", "needed": self.needed}
        for value, (mean, std, count) in sorted(self.settings.items()):
            out[f"mean_at_{value:g}"] = mean
            out[f"std_at_{value:g}"] = std
            out[f"episodes_at_{value:g}"] = count
        out.update({"rho": self.rho, "rho_low": self.rho_low, "rho_high": self.rho_high,
                    "difference": self.difference, "responds": self.responds})
        return out


def analyse(records: Iterable[EpisodeRecord], samples: int = 2000) -> list[ParamResult]:
    """Each parameter's result, from the controllability episodes among ``records``, in spec order."""
    pairs: dict[tuple[str, str], list[tuple[float, float]]] = defaultdict(list)
    for record in records:
        if record.job.study != CONTROLLABILITY:
            continue
        name = record.job.tags["param"]
        value = float(record.job.tags["value"])
        pairs[(record.job.scenario, name)].append((value, indicator_value(record.job.scenario, name, record.stats)))
    results = []
    for (scenario, name), values in pairs.items():
        spec_response = response(scenario, name)
        x = np.array([v for v, _ in values])
        y = np.array([m for _, m in values]) * spec_response.direction
        settings = {}
        for value in sorted(set(x.tolist())):
            chosen = y[x == value] * spec_response.direction
            settings[value] = (float(chosen.mean()), float(chosen.std(ddof=1)) if chosen.size > 1 else 0.0,
                               int(chosen.size))
        low, high = min(settings), max(settings)
        low_ci, high_ci = bootstrap_interval(x, y, samples) if len(set(x.tolist())) > 1 else (0.0, 0.0)
        results.append(ParamResult(
            scenario=scenario, parameter=name, indicator=spec_response.metric, direction=spec_response.direction,
            needed=spec_response.needed, settings=settings, rho=spearman(x, y), rho_low=low_ci, rho_high=high_ci,
            difference=spec_response.direction * (settings[high][0] - settings[low][0]),
        ))
    order = {name: i for scenario in {r.scenario for r in results} for i, name in enumerate(get_spec(scenario).names)}
    return sorted(results, key=lambda r: (r.scenario, order[r.parameter]))


def score(results: Sequence[ParamResult]) -> tuple[int, int]:
    """(parameters that respond, parameters measured)."""
    return sum(r.responds for r in results), len(results)


def summary_line(results: Sequence[ParamResult]) -> str:
    k, n = score(results)
    return f"controllable styles: {k} / {n}"
