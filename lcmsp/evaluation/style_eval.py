"""Multi-style policy evaluation from given style parameters, no translator involved.

* **Indicators** (Table 3): one target parameter at 0 / 0.5 / 1 (a Bool at
  0 / 1), every other parameter drawn at random per episode by the training
  style generator; the target's indicator (``Scenario.indicators``).
* **Combinations** (Table 11, D.2): every distinct labelled target of the
  instruction sets, played at its full style (unspecified parameters neutral)
  and judged with the Table 10 criteria; success per combination set.
* **Extremes** (Table 12, D.4.3): from a baseline of Float 0.5 with every
  option of a non-exclusive group on (the paper's "all Bool set to 1"; options
  of exclusive groups stay off), one parameter at a time at 0 and at 1, or one
  option group reduced to a single option; every in-game metric. ``params``
  picks rows: a Float's two, an option's one, and ``baseline`` the baseline
  itself (not a Table 12 row: the team's results at a neutral style).
* **Sweep** (Figure 13, D.4.2): one Float parameter from 0 to 1 in steps
  (0.05 gives 21 values), the others at the baseline.

Per-seed means are summarised as mean and std over seeds.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from envs.scenarios import MEETS, get_scenario
from envs.styles import StyleGenerator, StyleKind, StyleSpec, get_spec
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord, episode_seed
from lcmsp.evaluation.metrics import flat_metrics, indicator, judge, succeeded
from lcmsp.evaluation.stats import over_seeds
from lcmsp.instructions import Instruction, combination_sets

INDICATORS, COMBINATIONS, EXTREMES, SWEEP = "indicators", "combinations", "extremes", "sweep"
FLOAT_SETTINGS = (0.0, 0.5, 1.0)
BOOL_SETTINGS = (0.0, 1.0)


def _check_counts(episodes: int, seeds: Sequence[int]) -> None:
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if not seeds:
        raise ValueError("give at least one seed")


def _params(spec: StyleSpec, params: Sequence[str] | None, floats_only: bool = False) -> list[str]:
    names = list(params) if params else [p.name for p in (spec.float_params if floats_only else spec.params)]
    for name in names:
        param = spec.param(name)  # unknown names raise, listing the known ones
        if floats_only and param.kind is not StyleKind.FLOAT:
            raise ValueError(f"{name!r} is a Bool parameter; a sweep needs a Float parameter of {spec.scenario}")
    return names


def with_value(spec: StyleSpec, style: np.ndarray, name: str, value: float) -> np.ndarray:
    """``style`` with one parameter set; switching an exclusive option on switches its siblings off."""
    style = np.array(style, dtype=np.float32)
    param = spec.param(name)
    if param.kind is StyleKind.BOOL and value == 1.0 and spec.group_of(name).exclusive:
        for option in spec.group_of(name).options:
            style[spec.index(option)] = 0.0
    style[spec.index(name)] = value
    return spec.validate(style)


def baseline_style(spec: StyleSpec) -> np.ndarray:
    """Float 0.5; options of non-exclusive groups on, of exclusive groups off (D.4.3)."""
    style = spec.neutral()
    for group in spec.groups:
        if not group.exclusive:
            for option in group.options:
                style[spec.index(option)] = 1.0
    return style


# --------------------------------------------------------------- indicators
def indicator_jobs(
    scenario: str, episodes: int, seeds: Sequence[int], params: Sequence[str] | None = None, first_index: int = 0,
    study: str = INDICATORS, set_value: Callable[[StyleSpec, np.ndarray, str, float], np.ndarray] = with_value,
) -> list[EpisodeJob]:
    """Table 3's runs: each parameter at each setting, the others random per episode.

    ``set_value`` puts a parameter at a setting in a drawn style (the controllability
    study switches a Bool option's whole group off first); ``study`` names the jobs.
    """
    _check_counts(episodes, seeds)
    spec = get_spec(scenario)
    jobs = []
    for name in _params(spec, params):
        if study == INDICATORS:
            indicator(scenario, name)
        settings = FLOAT_SETTINGS if spec.param(name).kind is StyleKind.FLOAT else BOOL_SETTINGS
        for value in settings:
            key = f"{study}:{name}:{value}"
            for seed in seeds:
                for episode in range(episodes):
                    env_seed = episode_seed(seed, key, episode)
                    drawn = StyleGenerator(spec, seed=env_seed).sample()
                    jobs.append(EpisodeJob(
                        index=first_index + len(jobs), scenario=scenario, study=study,
                        style=tuple(float(v) for v in set_value(spec, drawn, name, value)), seed=int(seed),
                        episode=episode, env_seed=env_seed, tags={"param": name, "value": value},
                    ))
    return jobs


def indicator_rows(records: Iterable[EpisodeRecord]) -> list[dict[str, Any]]:
    """Table 3: the indicator's mean and std over seeds per parameter and setting."""
    groups: dict[tuple[str, str, float], dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for record in records:
        if record.job.study != INDICATORS:
            continue
        name, value = record.job.tags["param"], float(record.job.tags["value"])
        spec_indicator = indicator(record.job.scenario, name)
        metric = flat_metrics(record.job.scenario, record.stats)[spec_indicator.metric] * spec_indicator.scale
        groups[(record.job.scenario, name, value)][record.job.seed].append(metric)
    rows = []
    for (scenario, name, value), by_seed in groups.items():
        mean, std, n_seeds = over_seeds(by_seed)
        shown = indicator(scenario, name)
        rows.append({"scenario": scenario, "parameter": name, "indicator": shown.label, "unit": shown.unit,
                     "value": value, "episodes": sum(len(v) for v in by_seed.values()), "seeds": n_seeds,
                     "mean": mean, "std": std})
    return rows


# ------------------------------------------------------------- combinations
def combination_targets(instructions: Sequence[Instruction]) -> list[tuple[str, dict[str, float]]]:
    """Distinct (combination set, target) pairs of labelled instructions, in dataset order."""
    seen: dict[tuple[str, tuple], dict[str, float]] = {}
    for instruction in instructions:
        if instruction.tactic is None:
            seen.setdefault((instruction.set, instruction.target_key), dict(instruction.target))
    return [(set_name, target) for (set_name, _), target in seen.items()]


def target_label(target: dict[str, float]) -> str:
    return ", ".join(f"{name}={value:g}" for name, value in sorted(target.items()))


def combination_jobs(
    scenario: str, instructions: Sequence[Instruction], episodes: int, seeds: Sequence[int], first_index: int = 0
) -> list[EpisodeJob]:
    """Table 11's runs: each distinct target at its full style, K episodes per seed."""
    _check_counts(episodes, seeds)
    spec = get_spec(scenario)
    targets = combination_targets(instructions)
    if not targets:
        raise ValueError(f"no labelled instructions of {scenario} to take combination targets from")
    jobs = []
    for set_name, target in targets:
        label = target_label(target)
        for seed in seeds:
            for episode in range(episodes):
                jobs.append(EpisodeJob(
                    index=first_index + len(jobs), scenario=scenario, study=COMBINATIONS,
                    style=tuple(spec.to_vector(target, fill_neutral=True)), seed=int(seed), episode=episode,
                    env_seed=episode_seed(seed, f"{COMBINATIONS}:{label}", episode), target=target,
                    tags={"set": set_name, "label": label},
                ))
    return jobs


def combination_rows(records: Iterable[EpisodeRecord]) -> list[dict[str, Any]]:
    """Table 11: success rate per combination set (mean and std over seeds) and per target."""
    by_set: dict[tuple[str, str], dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    labels: dict[tuple[str, str], set[str]] = defaultdict(set)
    for record in records:
        if record.job.study != COMBINATIONS:
            continue
        key = (record.job.scenario, record.job.tags["set"])
        by_set[key][record.job.seed].append(float(succeeded(record.job.scenario, record.job.target, record.stats)))
        labels[key].add(record.job.tags["label"])
    rows = []
    for (scenario, set_name), by_seed in by_set.items():
        mean, std, n_seeds = over_seeds(by_seed)
        meta = combination_sets(scenario).get(set_name, ())
        rows.append({"scenario": scenario, "set": set_name, "meta_behaviours": ", ".join(meta),
                     "targets": len(labels[(scenario, set_name)]), "episodes": sum(len(v) for v in by_seed.values()),
                     "seeds": n_seeds, "success_mean": mean, "success_std": std})
    return rows


def combination_target_rows(records: Iterable[EpisodeRecord]) -> list[dict[str, Any]]:
    """Table 11 one level down: each distinct target's success (mean and std over seeds), set by set."""
    by_target: dict[tuple[str, str, str], dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for record in records:
        if record.job.study != COMBINATIONS:
            continue
        key = (record.job.scenario, record.job.tags["set"], record.job.tags["label"])
        by_target[key][record.job.seed].append(float(succeeded(record.job.scenario, record.job.target, record.stats)))
    rows = []
    for (scenario, set_name, label), by_seed in sorted(by_target.items(), key=lambda item: item[0][:2]):
        mean, std, n_seeds = over_seeds(by_seed)
        rows.append({"scenario": scenario, "set": set_name, "target": label,
                     "episodes": sum(len(v) for v in by_seed.values()), "seeds": n_seeds,
                     "success_mean": mean, "success_std": std})
    return rows


def criterion_rows(records: Iterable[EpisodeRecord]) -> list[dict[str, Any]]:
    """Each targeted parameter's own criterion over the combination episodes that ask for it, per asked value:
    how often it was met (mean and std over seeds), its indicator's mean and the share of those episodes that
    broke the scenario's precondition (highway: a crash; NaN without one), whatever the target's other
    parameters did; an episode that fails its target shows here which of its styles failed."""
    met: dict[tuple[str, str, float], dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    values: dict[tuple[str, str, float], list[float]] = defaultdict(list)
    broken: dict[tuple[str, str, float], list[float]] = defaultdict(list)
    for record in records:
        if record.job.study != COMBINATIONS:
            continue
        scenario = record.job.scenario
        precondition = get_scenario(scenario).precondition
        metrics = flat_metrics(scenario, record.stats)
        for name, verdict in judge(scenario, record.job.target, record.stats).items():
            key = (scenario, name, float(record.job.target[name]))
            met[key][record.job.seed].append(float(verdict))
            if precondition is not None:
                broken[key].append(float(not precondition(record.stats)))
            shown = indicator(scenario, name)
            if shown.metric != MEETS:
                values[key].append(metrics[shown.metric] * shown.scale)
    rows = []
    for (scenario, name, value), by_seed in sorted(met.items()):
        mean, std, n_seeds = over_seeds(by_seed)
        shown = indicator(scenario, name)
        observed = values.get((scenario, name, value))
        rows.append({"scenario": scenario, "parameter": name, "value": value,
                     "episodes": sum(len(v) for v in by_seed.values()), "seeds": n_seeds,
                     "met_mean": mean, "met_std": std, "indicator": shown.label if observed else "",
                     "unit": shown.unit if observed else "",
                     "indicator_mean": float(np.mean(observed)) if observed else float("nan"),
                     "precondition_failed": (float(np.mean(broken[(scenario, name, value)]))
                                             if (scenario, name, value) in broken else float("nan"))})
    return rows


# ----------------------------------------------------------------- extremes
BASELINE = "baseline"
"""The extremes study's name for the baseline style's own row (given in ``params``; Table 12 has none)."""


def extreme_styles(spec: StyleSpec, params: Sequence[str] | None = None) -> list[tuple[str, str, float, np.ndarray]]:
    """Table 12's rows: (label, parameter, value, style); with ``params`` only the rows of those parameters
    (a Float's two extremes, an option's row), and the baseline's own row for ``baseline``."""
    base = baseline_style(spec)
    rows = []
    if params is not None:
        known = [p.name for p in spec.params]
        unknown = [name for name in params if name not in known and name != BASELINE]
        if unknown:
            raise ValueError(f"no extremes row for {', '.join(map(repr, unknown))} in {spec.scenario}; give "
                             f"{BASELINE!r} or parameters of {', '.join(known)}")
        if BASELINE in params:
            rows.append((BASELINE, BASELINE, 0.5, base.copy()))
    for param in spec.float_params:
        for value in (0.0, 1.0):
            rows.append((f"{param.name}-{value:g}", param.name, value, with_value(spec, base, param.name, value)))
    for group in spec.groups:
        for option in group.options:
            style = base.copy()
            for other in group.options:
                style[spec.index(other)] = 0.0
            style[spec.index(option)] = 1.0
            rows.append((option, option, 1.0, style))
    if params is not None:
        rows = [row for row in rows if row[1] in params]
    return rows


def extreme_jobs(scenario: str, episodes: int, seeds: Sequence[int], params: Sequence[str] | None = None,
                 first_index: int = 0) -> list[EpisodeJob]:
    _check_counts(episodes, seeds)
    jobs = []
    for label, name, value, style in extreme_styles(get_spec(scenario), params):
        for seed in seeds:
            for episode in range(episodes):
                jobs.append(EpisodeJob(
                    index=first_index + len(jobs), scenario=scenario, study=EXTREMES, style=tuple(style),
                    seed=int(seed), episode=episode, env_seed=episode_seed(seed, f"{EXTREMES}:{label}", episode),
                    tags={"label": label, "param": name, "value": value},
                ))
    return jobs


def metric_rows(records: Iterable[EpisodeRecord], study: str, keys: Sequence[str]) -> list[dict[str, Any]]:
    """Every in-game metric's mean over episodes, and std over seeds, for each group of ``keys`` tags."""
    groups: dict[tuple, dict[int, list[dict[str, float]]]] = defaultdict(lambda: defaultdict(list))
    for record in records:
        if record.job.study == study:
            key = tuple(record.job.tags[k] for k in keys)
            groups[key][record.job.seed].append(flat_metrics(record.job.scenario, record.stats))
    rows = []
    for key, by_seed in groups.items():
        row: dict[str, Any] = dict(zip(keys, key))
        row["episodes"] = sum(len(v) for v in by_seed.values())
        names = next(iter(by_seed.values()))[0].keys()
        for name in names:
            mean, std, _ = over_seeds({seed: [m[name] for m in values] for seed, values in by_seed.items()})
            row[name] = mean
            row[f"{name}_std"] = std
        rows.append(row)
    return rows


# -------------------------------------------------------------------- sweep
def sweep_values(step: float) -> list[float]:
    """0 to 1 inclusive in ``step`` increments (0.05 gives 21 values)."""
    if not 0.0 < step <= 1.0:
        raise ValueError(f"sweep step must be in (0, 1], got {step}")
    count = int(round(1.0 / step))
    if abs(count * step - 1.0) > 1e-9:
        raise ValueError(f"sweep step {step} does not divide [0, 1] evenly")
    return [round(i * step, 6) for i in range(count + 1)]


def sweep_jobs(
    scenario: str, episodes: int, seeds: Sequence[int], params: Sequence[str] | None = None, step: float = 0.05,
    first_index: int = 0,
) -> list[EpisodeJob]:
    """Figure 13's runs: each Float parameter at every sweep value, the others at the baseline."""
    _check_counts(episodes, seeds)
    spec = get_spec(scenario)
    names = _params(spec, params, floats_only=True)
    if not names:
        raise ValueError(f"{scenario} has no Float style parameters to sweep")
    base = baseline_style(spec)
    jobs = []
    for name in names:
        for value in sweep_values(step):
            style = with_value(spec, base, name, value)
            for seed in seeds:
                for episode in range(episodes):
                    jobs.append(EpisodeJob(
                        index=first_index + len(jobs), scenario=scenario, study=SWEEP, style=tuple(style),
                        seed=int(seed), episode=episode,
                        env_seed=episode_seed(seed, f"{SWEEP}:{name}:{value}", episode),
                        tags={"param": name, "value": value},
                    ))
    return jobs


def sweep_rows(records: Sequence[EpisodeRecord]) -> list[dict[str, Any]]:
    """Figure 13: each swept parameter's indicator, mean and std over seeds, per value."""
    swept = [r for r in records if r.job.study == SWEEP]
    rows = []
    for row in metric_rows(swept, SWEEP, ("param", "value")):
        shown = indicator(swept[0].job.scenario, row["param"])
        rows.append({"parameter": row["param"], "value": float(row["value"]), "metric": shown.metric,
                     "indicator": shown.label, "episodes": row["episodes"],
                     "mean": row[shown.metric] * shown.scale, "std": row[f"{shown.metric}_std"] * shown.scale})
    order = {name: k for k, name in enumerate(dict.fromkeys(r["parameter"] for r in rows))}
    return sorted(rows, key=lambda r: (order[r["parameter"]], r["value"]))
