"""Instruction datasets: natural-language instructions labelled with their target style.

One JSONL file per scenario lies in ``lcmsp/instructions/data/``. Each line is
one instruction::

    {"id": "normal-001", "text": "...", "type": "normal", "set": "set-1",
     "target": {"speed": 1, "change_lane": 0}}

* ``type`` is one of the five instruction types of the paper's Table 1
  (``normal``, ``long``, ``short``, ``unseen``, ``inference``), or
  ``abstract`` for the 5v5 tactics;
* ``set`` names the combination set of Table 8 the target belongs to;
* ``target`` gives only the targeted style parameters: a Float parameter at an
  extreme (0 or 1), a Bool option as 1. Everything left out is neutral (Float
  0.5, options off; paper appendix D.2), so an option group may be targeted as
  "no preference" simply by leaving it out;
* 5v5 records carry ``"tactic"`` instead of a target (the tactics are abstract
  and have no single ground-truth style).

``unseen`` instructions are those of a few held-out target combinations: no
instruction of another type shares their target (paper appendix C), which
:func:`load_instructions` checks.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from envs.scenarios import TACTICS, get_scenario, scenario_names
from envs.styles import StyleKind, get_spec

NORMAL, LONG, SHORT, UNSEEN, INFERENCE = "normal", "long", "short", "unseen", "inference"
TYPES: tuple[str, ...] = (NORMAL, LONG, SHORT, UNSEEN, INFERENCE)
ABSTRACT = "abstract"
TRAINABLE_TYPES: tuple[str, ...] = (NORMAL, LONG, SHORT, INFERENCE)
"""Types split 80/20 between training and test (paper appendix D.3); unseen is test only."""


def combination_sets(scenario: str) -> Mapping[str, tuple[str, ...]]:
    """Table 8: each combination set of a scenario and the meta-behaviours (degree-table keys: Float
    parameter names and option-group names) its targets may set; empty for a tactics scenario (5v5)."""
    return get_scenario(scenario).combination_sets


def low_level_scenarios() -> tuple[str, ...]:
    """The scenarios whose instructions name targets in combination sets (not tactics)."""
    return scenario_names(lambda s: bool(s.combination_sets))


_DATA_DIR = Path(__file__).resolve().parent / "data"


@dataclass(frozen=True)
class Instruction:
    """One labelled instruction."""

    id: str
    scenario: str
    text: str
    type: str
    set: str
    target: Mapping[str, float] = field(default_factory=dict)
    tactic: str | None = None

    @property
    def target_key(self) -> tuple[tuple[str, float], ...]:
        """The target as a hashable, order-free key (for grouping by combination)."""
        return tuple(sorted((name, float(value)) for name, value in self.target.items()))

    def style(self) -> np.ndarray:
        """The full target style: targeted parameters as labelled, the rest neutral."""
        if self.tactic is not None:
            raise ValueError(f"instruction {self.id!r} is labelled with a tactic, not a style")
        return get_spec(self.scenario).to_vector(dict(self.target), fill_neutral=True)

    def degrees(self) -> dict[str, int]:
        """The target as a complete degree table (the form translators report)."""
        from lcmsp.translator import style_to_degrees

        return style_to_degrees(get_spec(self.scenario), self.style())

    def to_json(self) -> dict:
        record: dict = {"id": self.id, "text": self.text, "type": self.type, "set": self.set}
        if self.tactic is not None:
            record["tactic"] = self.tactic
        else:
            record["target"] = {name: _as_number(value) for name, value in self.target.items()}
        return record


@dataclass(frozen=True)
class InstructionSplit:
    """The paper's split with a validation part carved out of training."""

    train: list[Instruction]
    val: list[Instruction]
    test: list[Instruction]


# ----------------------------------------------------------------- helpers
def normalise_text(text: str) -> str:
    """Lower-case words only, for duplicate detection ("Fast, left!" == "fast left")."""
    return " ".join(re.findall(r"[a-z0-9']+", text.lower()))


def data_path(scenario: str) -> Path:
    """The shipped JSONL file of a scenario."""
    get_scenario(scenario)  # an unknown name raises, naming the known ones
    return _DATA_DIR / f"{scenario}.jsonl"


def _as_number(value: float) -> int | float:
    return int(value) if float(value).is_integer() else float(value)


def validate_target(scenario: str, set_name: str, target: Mapping[str, float]) -> dict[str, float]:
    """Check a target against the scenario's spec and combination set; return it as floats.

    A valid target sets at least one meta-behaviour of its set and nothing
    outside it; Float parameters only at 0 or 1 (the paper tests only the
    extremes, appendix C); Bool options only as 1, at most one per exclusive
    option group.
    """
    spec = get_spec(scenario)
    sets = combination_sets(scenario)
    if not sets:
        raise ValueError(f"scenario {scenario!r} has no combination sets (its instructions are tactics)")
    if set_name not in sets:
        raise ValueError(f"unknown combination set {set_name!r} for {scenario}; choose one of {', '.join(sets)}")
    if not isinstance(target, Mapping) or not target:
        raise ValueError(f"target must be a non-empty mapping of style parameters, got {target!r}")
    allowed = set(sets[set_name])
    values: dict[str, float] = {}
    chosen: dict[str, str] = {}
    for name, value in target.items():
        param = spec.param(name)  # raises naming the known parameters
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"target {name!r} = {value!r} is not a number")
        value = float(value)
        if param.kind is StyleKind.FLOAT:
            key = name
            if value not in (0.0, 1.0):
                raise ValueError(f"target {name!r} = {value} must be 0 or 1 (Float targets are extremes)")
        else:
            group = spec.group_of(name)
            key = group.name
            if value != 1.0:
                raise ValueError(f"target {name!r} = {value} must be 1; leave an option out for 'off'")
            if group.exclusive and key in chosen:
                raise ValueError(f"target sets both {chosen[key]!r} and {name!r} of the exclusive group {key!r}")
            chosen[key] = name
        if key not in allowed:
            raise ValueError(
                f"target {name!r} ({key}) is outside set {set_name!r}, which covers {', '.join(sorted(allowed))}"
            )
        values[name] = value
    return values


def _parse_record(scenario: str, raw: object, where: str) -> Instruction:
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(raw).__name__}")
    missing = [key for key in ("id", "text", "type", "set") if key not in raw]
    if missing:
        raise ValueError(f"{where}: missing {', '.join(missing)}")
    text = raw["text"]
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"{where}: text must be a non-empty string")
    kind = raw["type"]
    tactics = get_scenario(scenario).tactics
    if tactics:
        if kind != ABSTRACT:
            raise ValueError(f"{where}: 5v5 instructions have type {ABSTRACT!r}, got {kind!r}")
        tactic = raw.get("tactic")
        if tactic not in tactics:
            raise ValueError(f"{where}: tactic {tactic!r} is not one of {', '.join(tactics)}")
        return Instruction(str(raw["id"]), scenario, text.strip(), kind, str(raw["set"]), {}, tactic)
    if kind not in TYPES:
        raise ValueError(f"{where}: type {kind!r} is not one of {', '.join(TYPES)}")
    try:
        target = validate_target(scenario, raw["set"], raw.get("target") or {})
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None
    return Instruction(str(raw["id"]), scenario, text.strip(), kind, raw["set"], target)


def check_dataset(records: Sequence[Instruction]) -> None:
    """Dataset-wide checks: unique ids and texts, unseen targets held out of every other type."""
    seen_ids: dict[str, str] = {}
    seen_texts: dict[str, str] = {}
    for record in records:
        if record.id in seen_ids:
            raise ValueError(f"duplicate instruction id {record.id!r}")
        seen_ids[record.id] = record.text
        key = normalise_text(record.text)
        if key in seen_texts:
            raise ValueError(f"instruction {record.id!r} repeats {seen_texts[key]!r}: {record.text!r}")
        seen_texts[key] = record.id
    unseen = {r.target_key for r in records if r.type == UNSEEN}
    leaked = [r.id for r in records if r.type != UNSEEN and r.target_key in unseen]
    if leaked:
        raise ValueError(f"unseen targets also appear in other types (ids {', '.join(leaked[:5])})")


def load_instructions(
    scenario: str, types: Iterable[str] | None = None, path: str | Path | None = None
) -> list[Instruction]:
    """Load and check a scenario's instructions, optionally only the given types.

    ``path`` reads another file in the same format (a generated extension, say).
    Raises ``ValueError`` naming the line of the first bad record.
    """
    file = Path(path) if path is not None else data_path(scenario)
    if not file.is_file():
        raise ValueError(f"no instruction file for {scenario!r} at {file}")
    records = []
    with file.open(encoding="utf-8") as handle:
        for number, line in enumerate(handle, 1):
            if not line.strip():
                continue
            try:
                raw = json.loads(line)
            except json.JSONDecodeError as error:
                raise ValueError(f"{file.name}:{number}: not JSON ({error.msg})") from None
            records.append(_parse_record(scenario, raw, f"{file.name}:{number}"))
    check_dataset(records)
    if types is None:
        return records
    wanted = [types] if isinstance(types, str) else list(types)
    known = TYPES + (ABSTRACT,)
    for kind in wanted:
        if kind not in known:
            raise ValueError(f"unknown instruction type {kind!r}; choose from {', '.join(known)}")
    return [r for r in records if r.type in wanted]


def write_instructions(path: str | Path, records: Sequence[Instruction]) -> None:
    """Write records as JSONL (the format :func:`load_instructions` reads)."""
    check_dataset(records)
    with Path(path).open("w", encoding="utf-8") as handle:
        for record in records:
            handle.write(json.dumps(record.to_json(), ensure_ascii=False) + "\n")


def split(
    records: Sequence[Instruction],
    train_fraction: float = 0.8,
    val_fraction: float = 0.1,
    seed: int = 0,
) -> InstructionSplit:
    """The paper's split (appendix D.3), seeded and stratified by type.

    ``train_fraction`` of each of Normal, Long, Short and Inference goes to
    training, the rest and every Unseen instruction to test. ``val_fraction``
    of each type's training part is held out again for early stopping.
    """
    if not 0.0 < train_fraction < 1.0:
        raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction}")
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    rng = np.random.default_rng(seed)
    train: list[Instruction] = []
    val: list[Instruction] = []
    test: list[Instruction] = []
    for kind in TYPES:
        group = [r for r in records if r.type == kind]
        if kind == UNSEEN:
            test.extend(group)
            continue
        order = rng.permutation(len(group))
        n_train = int(round(train_fraction * len(group)))
        n_val = int(round(val_fraction * n_train))
        chosen = [group[i] for i in order]
        val.extend(chosen[:n_val])
        train.extend(chosen[n_val:n_train])
        test.extend(chosen[n_train:])
    unlabelled = [r.id for r in records if r.type not in TYPES]
    if unlabelled:
        raise ValueError(f"only style-labelled types can be split; got {len(unlabelled)} of another type")
    return InstructionSplit(train, val, test)


__all__ = [
    "ABSTRACT", "INFERENCE", "Instruction", "InstructionSplit", "LONG", "NORMAL", "SHORT", "TACTICS", "TRAINABLE_TYPES",
    "TYPES", "UNSEEN", "check_dataset", "combination_sets", "data_path", "low_level_scenarios", "load_instructions",
    "normalise_text", "split", "validate_target", "write_instructions",
]
