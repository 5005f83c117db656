"""Execution: a policy run under translated styles (paper appendix D.1, Table 2, Figures 4 and 5).

* **Execution success** (low-level scenarios): each instruction's translated
  style is played for K episodes per seed, and each episode is judged with the
  Table 10 criteria of the instruction's *label* (not of the translation), so a
  wrong translation can still succeed by chance (D.3). The success rate of a
  seed is the mean over instructions of their episodes' success rate; tables
  give the mean and std of that over seeds. An instruction whose translation
  failed counts as K failed episodes.
* **Tactics** (5v5, Figure 5): the same runs for the tactic instructions,
  measured by their in-game metrics, averaged per tactic and min-max
  normalised over tactics.

With several translation repeats, seed number ``i`` uses repeat ``i mod R``.
Every translator meets the same episode seeds for an instruction.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Iterable, Sequence

import numpy as np

from lcmsp.evaluation.alignment import TOTAL, TranslationRecord
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord, episode_seed
from lcmsp.evaluation.metrics import TACTIC_METRICS, flat_metrics, judge, succeeded
from lcmsp.evaluation.stats import mean_std, ordered_types, over_seeds

EXECUTION, TACTICS = "execution", "tactics"


def execution_jobs(
    translations: Sequence[TranslationRecord], episodes: int, seeds: Sequence[int], first_index: int = 0
) -> list[EpisodeJob]:
    """K episodes per seed for every successfully translated instruction (tactics get no target)."""
    if episodes < 1:
        raise ValueError(f"episodes per instruction must be at least 1, got {episodes}")
    if not seeds:
        raise ValueError("give at least one seed")
    by_instruction: dict[tuple[str, str], list[TranslationRecord]] = defaultdict(list)
    for record in translations:
        by_instruction[(record.translator, record.instruction_id)].append(record)
    jobs: list[EpisodeJob] = []
    for (translator, instruction_id), records in by_instruction.items():
        records = sorted(records, key=lambda r: r.repeat)
        for seed_number, seed in enumerate(seeds):
            translation = records[seed_number % len(records)]
            if translation.style is None:
                continue
            study = TACTICS if translation.tactic is not None else EXECUTION
            tags = {"translator": translator, "instruction_id": instruction_id, "type": translation.type,
                    "set": translation.set, "repeat": translation.repeat}
            if translation.tactic is not None:
                tags["tactic"] = translation.tactic
            for episode in range(episodes):
                jobs.append(EpisodeJob(
                    index=first_index + len(jobs), scenario=translation.scenario, study=study,
                    style=tuple(translation.style), seed=int(seed), episode=episode,
                    env_seed=episode_seed(seed, instruction_id, episode), target=translation.target, tags=tags,
                ))
    return jobs


def _instruction_success(
    translations: Sequence[TranslationRecord], records: Sequence[EpisodeRecord], seeds: Sequence[int]
) -> dict[tuple[str, str], dict[int, float]]:
    """(translator, instruction) -> seed -> success rate of its episodes (0 where its translation failed)."""
    outcomes: dict[tuple[str, str, int], list[bool]] = defaultdict(list)
    for record in records:
        if record.job.study != EXECUTION:
            continue
        tags = record.job.tags
        outcomes[(tags["translator"], tags["instruction_id"], record.job.seed)].append(
            succeeded(record.job.scenario, record.job.target, record.stats))
    rates: dict[tuple[str, str], dict[int, float]] = {}
    for translation in translations:
        if translation.target is None:
            continue
        key = (translation.translator, translation.instruction_id)
        rates[key] = {seed: float(np.mean(outcomes[(*key, seed)])) if outcomes.get((*key, seed)) else 0.0
                      for seed in seeds}
    return rates


def execution_rows(
    translations: Sequence[TranslationRecord], records: Sequence[EpisodeRecord], seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """Table 2's execution column / Figure 4: success rate per translator and instruction type, plus a total."""
    rates = _instruction_success(translations, records, seeds)
    if not rates:
        return []
    info = {(t.translator, t.instruction_id): t for t in translations}
    translated = {(t.translator, t.instruction_id) for t in translations if t.style is not None}
    episodes = defaultdict(int)
    for record in records:
        if record.job.study == EXECUTION:
            episodes[(record.job.tags["translator"], record.job.tags["instruction_id"])] += 1
    rows = []
    for translator in dict.fromkeys(key[0] for key in rates):
        own = [key for key in rates if key[0] == translator]
        for kind in [*ordered_types(info[key].type for key in own), TOTAL]:
            chosen = own if kind == TOTAL else [key for key in own if info[key].type == kind]
            per_seed = {seed: [rates[key][seed] for key in chosen] for seed in seeds}
            mean, std, n_seeds = over_seeds(per_seed)
            rows.append({
                "translator": translator, "scenario": info[chosen[0]].scenario, "type": kind,
                "instructions": len(chosen), "episodes": sum(episodes[key] for key in chosen), "seeds": n_seeds,
                "success_mean": mean, "success_std": std,
                "untranslated": sum(key not in translated for key in chosen),
            })
    return rows


def behaviour_rows(records: Sequence[EpisodeRecord]) -> list[dict[str, Any]]:
    """How often each targeted meta-behaviour met its own criterion, per translator (which one fails most)."""
    verdicts: dict[tuple[str, str], list[bool]] = defaultdict(list)
    for record in records:
        if record.job.study != EXECUTION:
            continue
        for name, verdict in judge(record.job.scenario, record.job.target, record.stats).items():
            verdicts[(record.job.tags["translator"], name)].append(verdict)
    return [{"translator": translator, "parameter": name, "episodes": len(values), "met_rate": float(np.mean(values))}
            for (translator, name), values in verdicts.items()]


def tactic_metric_rows(records: Iterable[EpisodeRecord], metrics: Sequence[str] = TACTIC_METRICS) -> list[dict[str, Any]]:
    """Figure 5: each in-game metric's mean per translator and tactic, raw and min-max normalised over the rows.

    A metric equal across all rows normalises to 0.5 (no spread to show).
    """
    groups: dict[tuple[str, str], list[dict[str, float]]] = defaultdict(list)
    for record in records:
        if record.job.study == TACTICS:
            groups[(record.job.tags["translator"], record.job.tags["tactic"])].append(
                flat_metrics(record.job.scenario, record.stats))
    rows = []
    for (translator, tactic), values in groups.items():
        row: dict[str, Any] = {"translator": translator, "tactic": tactic, "episodes": len(values)}
        for name in metrics:
            row[name] = mean_std([v[name] for v in values])[0]
        rows.append(row)
    for name in metrics:
        column = [row[name] for row in rows]
        low, high = min(column, default=0.0), max(column, default=0.0)
        for row in rows:
            row[f"{name}_norm"] = 0.5 if high == low else (row[name] - low) / (high - low)
    return rows
