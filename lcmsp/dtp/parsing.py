"""Reading the degree table out of what an LLM actually wrote.

LLMs rarely answer in exactly the requested format. :func:`parse_answer`
accepts (see docs/dtp.md for the full list):

* JSON in a code fence (with or without a language tag) or inline in the text;
* Python-dict style (single quotes, ``True``/``None``), trailing commas,
  ``//`` comments, unquoted keys;
* a table nested one level down (``{"reasoning": ..., "degrees": {...}}``) or
  a list of ``{"style": ..., "degree": ...}`` objects;
* a Markdown table, and runs of ``key: value`` pairs such as
  ``'Style-1': 3, 'Style-2': 2`` or ``- **Style-3 (Lose Goal)**: 9`` lines;
* keys ``Style-3``, ``style_3``, ``Style 3 (Lose Goal)``, the style's name
  (``lose_goal``), its meta-behaviour (``Lose Goal``), or a Bool option's name
  (``shot_goal_area: 1``);
* degrees as numbers or strings (``7``, ``"7"``, ``"7/10"``, ``"70%"``,
  ``"7 (high)"``, ``6.5`` rounded), options also by name or label, and
  ``null``/``"none"``/``"no preference"`` for no preference.

When several tables are found, the one naming the most styles wins, a real
table beats loose pairs, and among equals the last one wins (LLMs correct
themselves). Text after a ``</think>`` tag is searched first. Whatever the
parser had to guess or drop is reported in ``ParsedAnswer.warnings``; missing
and out-of-range styles are left to :func:`lcmsp.translator.degrees_to_style`,
which fills and clamps them with a warning of its own.
"""

from __future__ import annotations

import ast
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterator

from envs.styles import StyleSpec
from lcmsp.dtp.prompts import style_labels
from lcmsp.translator import FLOAT_DEGREES, NO_PREFERENCE, degree_keys


class NoDegreeTableError(ValueError):
    """The answer holds nothing that reads as a degree table."""


@dataclass
class ParsedAnswer:
    """The degree table found in an answer, the reasoning around it, and what was odd."""

    degrees: dict[str, int]
    reasoning: str
    warnings: list[str] = field(default_factory=list)
    table_text: str = ""


# ----------------------------------------------------------------- key names
def _normalise(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


@dataclass(frozen=True)
class _Target:
    """What a key in an answer refers to: a degree-table key, or one option of a group."""

    key: str
    option: int | None = None


class _KeyResolver:
    """Maps the many spellings of a style to its degree-table key."""

    def __init__(self, spec: StyleSpec) -> None:
        self.spec = spec
        self.keys = degree_keys(spec)
        self.names: dict[str, _Target] = {}
        for param in spec.float_params:
            self.names.setdefault(_normalise(param.meta_behaviour), _Target(param.name))
        for group in spec.groups:
            self.names.setdefault(_normalise(group.meta_behaviour), _Target(group.name))
            for index, option in enumerate(group.options):
                self.names.setdefault(_normalise(option), _Target(group.name, index))
        # The exact key wins over any other spelling (two-player "hold_ball"
        # is both a group and its only option).
        self.names.update({key: _Target(key) for key in self.keys})

    def resolve(self, raw: str, drop_leading_words: bool = False) -> _Target | None:
        name = _normalise(raw)
        number = re.match(r"style_?(\d+)(?:_|$)", name)
        if number:
            index = int(number.group(1)) - 1
            return _Target(self.keys[index]) if 0 <= index < len(self.keys) else None
        if name in self.names:
            return self.names[name]
        if drop_leading_words:  # "so the Lose Goal" -> "Lose Goal"
            words = name.split("_")
            for start in range(1, len(words)):
                tail = "_".join(words[start:])
                if tail in self.names:
                    return self.names[tail]
        return None


# -------------------------------------------------------------------- values
_NONE_WORDS = {"", "none", "null", "n_a", "na", "no_preference", "no", "any", "unspecified", "not_specified", "neutral"}
_NUMBER = re.compile(r"^([+-]?\d+(?:\.\d+)?)\s*(?:(/)\s*(\d+(?:\.\d+)?)|(%))?")


class _Unreadable(Exception):
    pass


def _read_number(value: Any) -> float | None:
    """A number from a JSON value: ``7``, ``"7"``, ``"7/10"``, ``"70%"``, ``"7 (high)"``; None for no preference."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise _Unreadable
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            raise _Unreadable
        return float(value)
    if isinstance(value, dict):
        for name in ("degree", "value", "level", "score", "rating", "option", "index"):
            if name in value:
                return _read_number(value[name])
        raise _Unreadable
    if not isinstance(value, str):
        raise _Unreadable
    text = value.strip().strip("*`'\"").strip()
    if _normalise(text) in _NONE_WORDS:
        return None
    match = _NUMBER.match(text)
    if not match:
        raise _Unreadable
    number = float(match.group(1))
    if match.group(2):
        denominator = float(match.group(3))
        if denominator <= 0:
            raise _Unreadable
        number = number / denominator * FLOAT_DEGREES
    elif match.group(4):
        number = number / 100 * FLOAT_DEGREES
    return number


def _as_degree(number: float, key: str, warnings: list[str]) -> int:
    rounded = math.floor(number + 0.5)
    if rounded != number:
        warnings.append(f"{key}: degree {number:g} is not a whole number, rounded to {rounded}")
    return int(rounded)


def _option_by_text(spec: StyleSpec, group_name: str, value: str) -> int | None:
    """An option index from an option's name, label or a unique part of its description."""
    group = next(g for g in spec.groups if g.name == group_name)
    wanted = _normalise(value)
    if not wanted:
        return None
    texts = [
        (index, [_normalise(name), _normalise(label), _normalise(spec.param(name).description)])
        for index, (name, label) in enumerate(zip(group.options, group.option_labels))
    ]
    exact = [index for index, forms in texts if wanted in forms[:2]]
    if len(exact) == 1:
        return exact[0]
    partial = [index for index, forms in texts if any(wanted in form for form in forms)]
    return partial[0] if len(partial) == 1 else None


# ------------------------------------------------------------ reading tables
class _TableReader:
    """Turns one candidate table (a mapping, or key/value pairs) into degrees."""

    def __init__(self, resolver: _KeyResolver) -> None:
        self.resolver = resolver
        self.spec = resolver.spec
        self.floats = {p.name for p in self.spec.float_params}

    def read(self, pairs: list[tuple[str, Any]], loose_keys: bool = False) -> tuple[dict[str, int], list[str]]:
        degrees: dict[str, int] = {}
        warnings: list[str] = []
        for raw_key, value in pairs:
            target = self.resolver.resolve(str(raw_key), drop_leading_words=loose_keys)
            if target is None:
                if not loose_keys:
                    warnings.append(f"ignored unknown style key {str(raw_key)!r}")
                continue
            degree = self._degree(target, value, warnings)
            if degree is None:
                continue
            key = target.key
            if key in degrees and degrees[key] != degree:
                warnings.append(f"{key}: given twice ({degrees[key]} and {degree}), kept the later {degree}")
            degrees[key] = degree
        return degrees, warnings

    def _degree(self, target: _Target, value: Any, warnings: list[str]) -> int | None:
        key = target.key
        if target.option is not None:  # "shot_goal_area": 1 / true
            on = value is True or (not isinstance(value, bool) and _truthy_number(value))
            return target.option if on else None
        is_float = key in self.floats
        if isinstance(value, bool) and not is_float:
            group = next(g for g in self.spec.groups if g.name == key)
            if len(group.options) == 1:  # an on/off preference
                return 0 if value else NO_PREFERENCE
        try:
            number = _read_number(value)
        except _Unreadable:
            if not is_float and isinstance(value, str):
                option = _option_by_text(self.spec, key, value)
                if option is not None:
                    return option
            warnings.append(f"{key}: could not read {value!r} as a degree, ignored")
            return None
        if number is None:
            if is_float:
                warnings.append(f"{key}: no degree given ({value!r}), set to neutral {FLOAT_DEGREES // 2}")
                return FLOAT_DEGREES // 2
            return NO_PREFERENCE
        return _as_degree(number, key, warnings)


def _truthy_number(value: Any) -> bool:
    try:
        number = _read_number(value)
    except _Unreadable:
        return False
    return number is not None and number > 0


# -------------------------------------------------------- finding candidates
@dataclass
class _Candidate:
    start: int
    end: int
    rank: int  # fence 3, inline object 2, Markdown table 1, loose pairs 0
    degrees: dict[str, int]
    warnings: list[str]
    reasoning_inside: str = ""  # a "reasoning" field found inside a JSON answer


_FENCE = re.compile(r"```[ \t]*([\w+-]*)[ \t]*\n?(.*?)```", re.S)
_PAIR = re.compile(
    r"""(?:(?P<q>["'`])(?P<qkey>[^"'`\n]{1,80})(?P=q)
         |(?P<key>[A-Za-z][\w-]*(?:[ ][A-Za-z][\w-]*){0,3}))
        [*_]*[ \t]*(?:\([^()\n]{0,80}\))?[ \t]*[*_]*[ \t]*
        [:=][ \t]*[*_]*[ \t]*
        (?P<value>"[^"\n]{0,40}"|'[^'\n]{0,40}'|[+-]?\d+(?:\.\d+)?(?:[ \t]*/[ \t]*\d+)?%?
                 |null|None|true|false|True|False)
        (?![\w]|\.\d)""",
    re.X,
)
_WORDS = {"null": None, "None": None, "true": True, "True": True, "false": False, "False": False}
_REASONING_FIELDS = ("reasoning", "reason", "explanation", "thoughts", "analysis")
_PAIR_GAP_CHARS = 120  # pairs further apart than this, or across a blank line, are separate runs
_MD_ROW = re.compile(r"^[ \t]*\|(.+)\|[ \t]*$", re.M)


def _balanced_objects(text: str) -> Iterator[tuple[int, int]]:
    """Spans of the outermost ``{...}`` / ``[...]`` in ``text``, skipping brackets inside quotes."""
    depth, start, quote, escaped = 0, -1, "", False
    for index, char in enumerate(text):
        if quote:
            if escaped:
                escaped = False
            elif char == "\\":
                escaped = True
            elif char == quote or char == "\n":
                quote = ""
            continue
        if char in "\"'" and depth:
            # An apostrophe inside a word ("don't") opens no string.
            if char == "'" and index and text[index - 1].isalnum():
                continue
            quote = char
        elif char in "{[":
            if depth == 0:
                start = index
            depth += 1
        elif char in "}]" and depth:
            depth -= 1
            if depth == 0:
                yield start, index + 1


def _literal(text: str) -> Any:
    """``text`` as JSON, as a Python literal, or after light repairs; raises ValueError if none work."""
    for attempt in (text, _repair(text)):
        try:
            return json.loads(attempt)
        except json.JSONDecodeError:
            pass
        try:
            return ast.literal_eval(attempt)
        except (ValueError, SyntaxError, MemoryError, RecursionError):
            pass
        python_words = re.sub(r"\btrue\b", "True", re.sub(r"\bfalse\b", "False", re.sub(r"\bnull\b", "None", attempt)))
        try:
            return ast.literal_eval(python_words)
        except (ValueError, SyntaxError, MemoryError, RecursionError):
            pass
    raise ValueError("not a literal")


def _repair(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r"(^|[\s,{\[])//[^\n]*", r"\1", text)  # // comments, not the // of a URL
    text = re.sub(r"#[^\n\"']*$", "", text, flags=re.M)
    text = re.sub(r",\s*([}\]])", r"\1", text)
    return re.sub(r"([{,]\s*)([A-Za-z_][\w\- ]*?)\s*:", r'\1"\2":', text)  # unquoted keys


class _AnswerParser:
    def __init__(self, spec: StyleSpec) -> None:
        self.resolver = _KeyResolver(spec)
        self.reader = _TableReader(self.resolver)

    def candidates(self, text: str, offset: int) -> list[_Candidate]:
        found: list[_Candidate] = []
        fenced: list[tuple[int, int]] = []
        for match in _FENCE.finditer(text):
            fenced.append(match.span())
            body = match.group(2)
            candidate = self._from_object_text(body, offset + match.start(), offset + match.end(), rank=3)
            if candidate is None:  # prose in the fence around an object
                for start, end in _balanced_objects(body):
                    candidate = self._from_object_text(body[start:end], offset + match.start(), offset + match.end(), 3)
                    if candidate:
                        found.append(candidate)
            else:
                found.append(candidate)
        for start, end in _balanced_objects(text):
            if any(f_start <= start and end <= f_end for f_start, f_end in fenced):
                continue
            candidate = self._from_object_text(text[start:end], offset + start, offset + end, rank=2)
            if candidate:
                found.append(candidate)
        found.extend(self._markdown_tables(text, offset))
        found.extend(self._pair_runs(text, offset))
        return found

    def _from_object_text(self, body: str, start: int, end: int, rank: int) -> _Candidate | None:
        try:
            value = _literal(body.strip())
        except ValueError:
            return None
        return self._from_value(value, start, end, rank)

    def _from_value(self, value: Any, start: int, end: int, rank: int) -> _Candidate | None:
        """A candidate from a parsed literal, looking one level down for a nested table."""
        reasoning = ""
        if isinstance(value, dict):
            texts = {name: value[name] for name in _REASONING_FIELDS if isinstance(value.get(name), str)}
            reasoning = "\n\n".join(texts.values())
            value = {key: inner for key, inner in value.items() if key not in texts}
        options = [value]
        if isinstance(value, dict):
            options += [inner for inner in value.values() if isinstance(inner, (dict, list))]
        best: tuple[dict[str, int], list[str]] | None = None
        for option in options:
            pairs = _pairs_of(option)
            if pairs is None:
                continue
            degrees, warnings = self.reader.read(pairs, loose_keys=option is not value)
            if degrees and (best is None or len(degrees) > len(best[0])):
                best = degrees, warnings
        if best is None:
            return None
        return _Candidate(start, end, rank, best[0], best[1], reasoning)

    def _markdown_tables(self, text: str, offset: int) -> Iterator[_Candidate]:
        rows: list[tuple[int, int, list[str]]] = []
        for match in _MD_ROW.finditer(text):
            if rows and text[rows[-1][1]:match.start()].strip():
                yield from self._markdown_candidate(rows, offset)
                rows = []
            rows.append((match.start(), match.end(), [cell.strip() for cell in match.group(1).split("|")]))
        yield from self._markdown_candidate(rows, offset)

    def _markdown_candidate(self, rows: list[tuple[int, int, list[str]]], offset: int) -> Iterator[_Candidate]:
        pairs: list[tuple[str, Any]] = []
        for _start, _end, cells in rows:
            for index, cell in enumerate(cells):
                if self.resolver.resolve(cell.strip("*` ")) is None:
                    continue
                value = next((c for c in cells[index + 1:] if _is_value_cell(c)), None)
                if value is not None:
                    pairs.append((cell.strip("*` "), value.strip("*` ")))
                break
        if pairs:
            degrees, warnings = self.reader.read(pairs, loose_keys=True)
            if degrees:
                yield _Candidate(offset + rows[0][0], offset + rows[-1][1], 1, degrees, warnings)

    def _pair_runs(self, text: str, offset: int) -> Iterator[_Candidate]:
        run: list[re.Match] = []
        position = 0
        while (match := _PAIR.search(text, position)) is not None:
            key = match.group("qkey") or match.group("key")
            if self.resolver.resolve(key, drop_leading_words=True) is None:
                # "levels are: 'Style-1': 3" reads "levels are" as a key first;
                # what looked like its value may be the real key.
                position = match.start("value")
                continue
            position = match.end()
            if run:
                gap = text[run[-1].end():match.start()]
                if len(gap) > _PAIR_GAP_CHARS or re.search(r"\n[ \t]*\n", gap):
                    yield from self._pair_candidate(run, offset)
                    run = []
            run.append(match)
        yield from self._pair_candidate(run, offset)

    def _pair_candidate(self, run: list[re.Match], offset: int) -> Iterator[_Candidate]:
        if not run:
            return
        pairs = []
        for match in run:
            raw = match.group("value")
            value = _WORDS[raw] if raw in _WORDS else raw[1:-1] if raw[0] in "\"'" else raw
            pairs.append((match.group("qkey") or match.group("key"), value))
        degrees, warnings = self.reader.read(pairs, loose_keys=True)
        if degrees:
            yield _Candidate(offset + run[0].start(), offset + run[-1].end(), 0, degrees, warnings)


def _is_value_cell(cell: str) -> bool:
    cell = cell.strip("*` ")
    try:
        return _read_number(cell) is not None or _normalise(cell) in ("no_preference", "none")
    except _Unreadable:
        return False


def _pairs_of(value: Any) -> list[tuple[str, Any]] | None:
    """Key/value pairs of a dict, or of a list of ``{"style": ..., "degree": ...}`` objects."""
    if isinstance(value, dict):
        return [(str(k), v) for k, v in value.items()]
    if isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
        pairs = []
        for item in value:
            key = next((item[n] for n in ("style", "name", "key", "parameter", "id") if n in item), None)
            degree = next((item[n] for n in ("degree", "value", "level", "score", "option") if n in item), None)
            if key is not None:
                pairs.append((str(key), degree))
        return pairs or None
    return None


def parse_answer(spec: StyleSpec, text: str) -> ParsedAnswer:
    """Find the degree table in an LLM's answer; raise :class:`NoDegreeTableError` when there is none.

    The returned degrees may be partial or out of range: map them with
    :func:`lcmsp.translator.degrees_to_style`, which fills and clamps them.
    """
    parser = _AnswerParser(spec)
    think_end = text.rfind("</think>")
    regions = [(think_end + len("</think>"), text[think_end + len("</think>"):])] if think_end >= 0 else []
    regions.append((0, text))
    for offset, region in regions:
        candidates = parser.candidates(region, offset)
        if candidates:
            best = max(candidates, key=lambda c: (len(c.degrees), c.rank, c.end))
            reasoning = (text[:best.start].rstrip() + "\n\n" + text[best.end:].lstrip()).strip()
            if best.reasoning_inside:
                reasoning = (reasoning + "\n\n" + best.reasoning_inside).strip()
            reasoning = re.sub(r"<think>\s*|\s*</think>", "\n", reasoning).strip()
            return ParsedAnswer(best.degrees, reasoning, best.warnings, text[best.start:best.end])
    labels = ", ".join(f"{label}/{key}" for key, label in list(style_labels(spec).items())[:3])
    raise NoDegreeTableError(
        f"no degree table in the LLM's answer: found no JSON object or 'style: degree' pairs naming a "
        f"{spec.scenario} style (such as {labels}); the answer began {text.strip()[:120]!r}"
    )

