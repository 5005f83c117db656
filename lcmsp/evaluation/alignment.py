"""Alignment: how well a translator's style parameters match the instructions' labels (paper 5.1, D.3, D.4.1).

* **Exact match** (Table 2 "alignment accuracy", Figure 11): the translated
  style equals the label's full style, targeted parameters as labelled and the
  rest neutral (Float 0.5, options off), the same test as
  :func:`lcmsp.instructions.generator.translator_checker`.
* **Level match**, a looser reading: Float parameters only have to fall in the
  label's band (below 0.25, 0.25-0.75, above 0.75; the bands the highway
  criteria use), options must still be equal. It separates "said 0.9 for
  fast" from "got the behaviour wrong".
* **Per key**: how often each degree-table key (a Float parameter or an option
  group) matches, to see which meta-behaviour a translator misses.
* **Tactic styles** (Figure 12): for the 5v5 tactics, which have no single
  label, the distribution of each style parameter over repeated translations.

Means and standard deviations are over translation repeats.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from envs.styles import StyleKind, StyleSpec, get_spec
from lcmsp.evaluation.stats import mean_std, ordered_types
from lcmsp.instructions import Instruction

TOTAL = "total"
_LOW_BAND, _HIGH_BAND = 0.25, 0.75


@dataclass
class TranslationRecord:
    """One translation of one instruction, as saved in ``raw/translations.jsonl``."""

    translator: str
    scenario: str
    instruction_id: str
    text: str
    type: str
    set: str
    repeat: int
    style: list[float] | None
    """None when the translation failed (``error`` says why)."""
    target: dict[str, float] | None = None
    tactic: str | None = None
    degrees: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    error: str | None = None
    seconds: float = 0.0

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "TranslationRecord":
        try:
            return cls(**data)
        except TypeError as error:
            raise ValueError(f"not a translation record ({error})") from None

    def label_style(self) -> np.ndarray:
        if self.target is None:
            raise ValueError(f"instruction {self.instruction_id!r} has no style label (a tactic)")
        return get_spec(self.scenario).to_vector(self.target, fill_neutral=True)


def translate_instructions(
    translator: Any,
    name: str,
    instructions: Sequence[Instruction],
    repeats: int = 1,
    progress: bool = True,
    errors: tuple[type[BaseException], ...] = (),
) -> list[TranslationRecord]:
    """Translate every instruction ``repeats`` times.

    A translator with ``translate_many`` (TALAR) gets one batch per repeat.
    Exceptions of the ``errors`` types (an LLM that failed) are recorded in
    the record instead of stopping the study.
    """
    from tqdm import tqdm

    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    records: list[TranslationRecord] = []
    bar = tqdm(total=repeats * len(instructions), desc=f"translate ({name})", unit="instr", disable=not progress)
    try:
        for repeat in range(repeats):
            batch = getattr(translator, "translate_many", None)
            if batch is not None and instructions:
                scenario = instructions[0].scenario
                start = time.perf_counter()
                translations = batch(scenario, [i.text for i in instructions])
                each = (time.perf_counter() - start) / len(instructions)
                for instruction, translation in zip(instructions, translations):
                    records.append(_record(name, instruction, repeat, translation, None, each))
                bar.update(len(instructions))
                continue
            for instruction in instructions:
                start = time.perf_counter()
                try:
                    translation, error = translator.translate(instruction.scenario, instruction.text), None
                except errors as failure:
                    translation, error = None, f"{type(failure).__name__}: {failure}"
                records.append(_record(name, instruction, repeat, translation, error, time.perf_counter() - start))
                bar.update()
    finally:
        bar.close()
    return records


def _record(name: str, instruction: Instruction, repeat: int, translation, error: str | None, seconds: float) -> TranslationRecord:
    return TranslationRecord(
        translator=name,
        scenario=instruction.scenario,
        instruction_id=instruction.id,
        text=instruction.text,
        type=instruction.type,
        set=instruction.set,
        repeat=repeat,
        style=None if translation is None else [round(float(v), 6) for v in translation.style],
        target=None if instruction.tactic is not None else {k: float(v) for k, v in instruction.target.items()},
        tactic=instruction.tactic,
        degrees={} if translation is None else {k: int(v) for k, v in translation.degrees.items()},
        warnings=[] if translation is None else list(translation.warnings),
        error=error,
        seconds=round(seconds, 4),
    )


# ----------------------------------------------------------------- matching
def exact_match(spec: StyleSpec, style: Sequence[float] | None, label: np.ndarray) -> bool:
    """The translated style is the label's full style (float32 rounding aside)."""
    return style is not None and bool(np.allclose(np.asarray(style, dtype=np.float64), label, atol=1e-6))


def _band(value: float) -> int:
    return 0 if value < _LOW_BAND else (2 if value > _HIGH_BAND else 1)


def level_match(spec: StyleSpec, style: Sequence[float] | None, label: np.ndarray) -> bool:
    """Float parameters in the label's band, options exactly as labelled."""
    if style is None:
        return False
    for param, got, want in zip(spec.params, style, label):
        if param.kind is StyleKind.FLOAT:
            if _band(float(got)) != _band(float(want)):
                return False
        elif abs(float(got) - float(want)) > 1e-6:
            return False
    return True


def key_matches(spec: StyleSpec, style: Sequence[float] | None, label: np.ndarray) -> dict[str, bool]:
    """Per degree-table key: a Float parameter's exact value, an option group's options."""
    result: dict[str, bool] = {}
    got = np.asarray(style, dtype=np.float64) if style is not None else None
    for param in spec.float_params:
        i = spec.index(param.name)
        result[param.name] = got is not None and abs(got[i] - label[i]) <= 1e-6
    for group in spec.groups:
        rows = [spec.index(name) for name in group.options]
        result[group.name] = got is not None and bool(np.allclose(got[rows], label[rows], atol=1e-6))
    return result


# ------------------------------------------------------------------- tables
def alignment_rows(records: Iterable[TranslationRecord]) -> list[dict[str, Any]]:
    """Table 2's alignment column: exact and level match per translator and instruction type, plus a total."""
    labelled = [r for r in records if r.target is not None]
    rows = []
    for translator in _ordered(r.translator for r in labelled):
        own = [r for r in labelled if r.translator == translator]
        for kind in [*ordered_types(r.type for r in own), TOTAL]:
            chosen = own if kind == TOTAL else [r for r in own if r.type == kind]
            exact, level = _per_repeat(chosen)
            exact_mean, exact_std = mean_std(exact)
            level_mean, level_std = mean_std(level)
            rows.append({
                "translator": translator, "scenario": chosen[0].scenario, "type": kind,
                "instructions": len({r.instruction_id for r in chosen}), "repeats": len(exact),
                "exact_mean": exact_mean, "exact_std": exact_std, "level_mean": level_mean, "level_std": level_std,
                "failed": sum(r.style is None for r in chosen),
            })
    return rows


def _per_repeat(records: Sequence[TranslationRecord]) -> tuple[list[float], list[float]]:
    """Exact- and level-match rates of each repeat."""
    exact, level = [], []
    for repeat in sorted({r.repeat for r in records}):
        chosen = [r for r in records if r.repeat == repeat]
        spec = get_spec(chosen[0].scenario)
        labels = [r.label_style() for r in chosen]
        exact.append(float(np.mean([exact_match(spec, r.style, y) for r, y in zip(chosen, labels)])))
        level.append(float(np.mean([level_match(spec, r.style, y) for r, y in zip(chosen, labels)])))
    return exact, level


def key_rows(records: Iterable[TranslationRecord]) -> list[dict[str, Any]]:
    """Match rate of every degree-table key per translator, over all labelled translations."""
    labelled = [r for r in records if r.target is not None]
    rows = []
    for translator in _ordered(r.translator for r in labelled):
        own = [r for r in labelled if r.translator == translator]
        spec = get_spec(own[0].scenario)
        matches = [key_matches(spec, r.style, r.label_style()) for r in own]
        for key in matches[0]:
            rows.append({"translator": translator, "key": key, "match_rate": float(np.mean([m[key] for m in matches])),
                         "translations": len(matches)})
    return rows


def tactic_style_rows(records: Iterable[TranslationRecord]) -> list[dict[str, Any]]:
    """Figure 12: each style parameter's distribution per translator and tactic over all translations."""
    tactics = [r for r in records if r.tactic is not None and r.style is not None]
    rows = []
    for translator in _ordered(r.translator for r in tactics):
        own = [r for r in tactics if r.translator == translator]
        spec = get_spec(own[0].scenario)
        for tactic in _ordered(r.tactic for r in own):
            values = np.array([r.style for r in own if r.tactic == tactic], dtype=np.float64)
            for i, name in enumerate(spec.names):
                column = values[:, i]
                q1, median, q3 = np.percentile(column, [25, 50, 75])
                rows.append({
                    "translator": translator, "tactic": tactic, "parameter": name, "translations": len(column),
                    "mean": float(column.mean()), "std": float(column.std()), "min": float(column.min()),
                    "q1": float(q1), "median": float(median), "q3": float(q3), "max": float(column.max()),
                })
    return rows


def _ordered(values: Iterable[Any]) -> list[Any]:
    """Distinct values in first-seen order."""
    return list(dict.fromkeys(values))
