"""Growing the instruction sets with an LLM (paper appendix C).

For each target of a combination set (every combination of its
meta-behaviours, "no preference" included, as appendix C traverses them) the
generator writes a prompt that explains the target in words, shows a few
instructions of the same type for *other* targets as examples, and asks for
numbered lines. What comes back is kept only if it passes:

* parsing: one numbered or bulleted line per instruction, quotes stripped;
* form: length within the type's bounds (Short is terse, Long is long);
* de-duplication: no repeat, after normalisation, of the dataset or the batch;
* label checks: the target is valid for the scenario and set
  (:func:`~lcmsp.instructions.validate_target`), and, when a ``checker`` is
  given (a translator, say), the checker must agree with the label.

It depends only on the :class:`~lcmsp.llm.base.LLMClient` protocol.
"""

from __future__ import annotations

import itertools
import re
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from envs.scenarios import get_scenario
from envs.styles import StyleKind, get_spec
from lcmsp.instructions import (
    ABSTRACT, INFERENCE, LONG, NORMAL, SHORT, TYPES, UNSEEN, Instruction, combination_sets, normalise_text,
    validate_target,
)
from lcmsp.llm.base import LLMClient, LLMError

# What each tactic asks of a team, for the 5v5 prompt (our wording).
TACTIC_DESCRIPTIONS: dict[str, str] = {
    "positive_attack": "attack with intent and keep the initiative, while keeping enough cover at the back",
    "all_out_attack": "commit every player forward and chase goals with no regard for defending",
    "balanced_play": "keep attack and defence in equal measure with an organised, neutral shape",
    "counter_attack": "defend deep and compact, then break forward fast when the ball is won",
    "park_the_bus": "defend deep with everyone behind the ball and no interest in attacking",
    "tiki_taka": "keep possession with many short passes, close spacing and quick pressing to win the ball back",
}

# Word-count bounds per form (inclusive); unseen is written in any of the three forms.
WORD_BOUNDS: dict[str, tuple[int, int]] = {
    NORMAL: (4, 30), SHORT: (1, 8), LONG: (18, 90), INFERENCE: (4, 60), UNSEEN: (1, 90), ABSTRACT: (4, 40),
}

_FORM_GUIDE = {
    NORMAL: "one plain sentence of 6 to 20 words that states the behaviour directly",
    SHORT: "an extremely concise command of at most 6 words",
    LONG: "a long instruction of 25 to 60 words, with extra adjectives, reasons and asides, that still states the behaviour",
    INFERENCE: ("a sentence that never names the behaviour but describes a situation, a wish or a role "
                "from which a reader can deduce it"),
}

_NUMBERED = re.compile(r"^\s*(?:\d+\s*[.):-]|[-*\u2022])\s*(.+?)\s*$")


@dataclass
class GeneratorConfig:
    """How many instructions to ask for and how hard to try."""

    per_target: int = 10
    """Instructions wanted per target (appendix C asks for ten)."""
    max_calls: int = 3
    """LLM calls per target before settling for fewer."""
    examples: int = 3
    """Few-shot example instructions per prompt, taken from the dataset."""
    temperature: float = 0.9
    """Sampling temperature passed to the client."""
    max_tokens: int | None = 1200
    """Answer length limit passed to the client."""
    seed: int = 0
    """Seed of the example choice."""


@dataclass
class GenerationReport:
    """What one call of :meth:`InstructionGenerator.generate` kept and why it dropped the rest."""

    accepted: list[Instruction] = field(default_factory=list)
    rejected: Counter = field(default_factory=Counter)
    calls: int = 0


def describe_target(scenario: str, target: Mapping[str, float]) -> str:
    """The target in words, from the style spec (the command line of appendix C's prompt)."""
    spec = get_spec(scenario)
    parts = []
    for name, value in target.items():
        param = spec.param(name)
        if param.kind is StyleKind.FLOAT:
            parts.append(f"{param.meta_behaviour}: {param.high if value >= 0.5 else param.low}")
        else:
            parts.append(f"{param.meta_behaviour}: {param.description}")
    return "; ".join(parts)


def enumerate_targets(scenario: str, set_name: str) -> list[dict[str, float]]:
    """Every target of a combination set: each Float at 0, 1 or untargeted, each group at an option or none.

    The all-untargeted combination is left out. Single-option groups (pass,
    hold ball) contribute "on" or "no preference".
    """
    spec = get_spec(scenario)
    try:
        keys = combination_sets(scenario)[set_name]
    except KeyError:
        raise ValueError(f"no combination set {set_name!r} for scenario {scenario!r}") from None
    groups = {g.name: g for g in spec.groups}
    choices: list[list[dict[str, float]]] = []
    for key in keys:
        if key in groups:
            choices.append([{}] + [{option: 1.0} for option in groups[key].options])
        else:
            choices.append([{}, {key: 0.0}, {key: 1.0}])
    targets = []
    for combination in itertools.product(*choices):
        target: dict[str, float] = {}
        for part in combination:
            target.update(part)
        if target:
            targets.append(target)
    return targets


def parse_lines(answer: str) -> list[str]:
    """Instructions from an LLM answer: numbered or bulleted lines, else non-empty lines."""
    lines = [line for line in answer.splitlines() if line.strip()]
    numbered = [m.group(1) for m in (_NUMBERED.match(line) for line in lines) if m]
    chosen = numbered if numbered else [line.strip() for line in lines]
    return [text.strip().strip("\"'\u201c\u201d").strip() for text in chosen if text.strip().strip("\"'")]


def translator_checker(translator) -> Callable[[Instruction], bool]:
    """A label check that keeps an instruction only if ``translator`` maps it to exactly its labelled style.

    ``translator`` is anything with ``translate(scenario, text) -> Translation``
    (DTP with another LLM, or TALAR): a second opinion on the label.
    """

    def agrees(record: Instruction) -> bool:
        translation = translator.translate(record.scenario, record.text)
        return bool(np.array_equal(np.asarray(translation.style), record.style()))

    return agrees


class InstructionGenerator:
    """Asks an LLM for more instructions of one scenario and keeps those that pass the checks."""

    def __init__(
        self,
        client: LLMClient,
        scenario: str,
        existing: Sequence[Instruction] = (),
        config: GeneratorConfig | None = None,
        checker: Callable[[Instruction], bool] | None = None,
    ) -> None:
        get_spec(scenario)
        self.client = client
        self.scenario = scenario
        self.config = config or GeneratorConfig()
        self.checker = checker
        self.records: list[Instruction] = list(existing)
        self._seen = {normalise_text(r.text) for r in self.records}
        self._rng = np.random.default_rng(self.config.seed)

    # ------------------------------------------------------------- prompts
    def _examples(self, kind: str, exclude: tuple) -> list[Instruction]:
        """Instructions of the same type (the form, for unseen) with another target; never unseen ones."""
        form = NORMAL if kind == UNSEEN else kind
        pool = [r for r in self.records if r.type == form and r.target_key != exclude]
        if not pool:
            return []
        picks = self._rng.choice(len(pool), size=min(self.config.examples, len(pool)), replace=False)
        return [pool[int(i)] for i in picks]

    def prompt(self, kind: str, set_name: str, target: Mapping[str, float], form: str | None = None) -> list[dict]:
        """The chat messages asking for ``per_target`` instructions of one type and target."""
        form = form or (NORMAL if kind == UNSEEN else kind)
        subject = get_scenario(self.scenario).subject
        lines = [
            f"You write natural-language commands for {subject}. Each command asks for a behaviour.",
            f"Write {self.config.per_target} different commands for the behaviour below, one per line, "
            "each starting with its number and a full stop.",
            f"Each command is {_FORM_GUIDE[form]}.",
            "Vary the length, the punctuation, the word order and the vocabulary; use synonyms and aliases.",
            "Ask only for what the behaviour names: add no other wish.",
        ]
        for example in self._examples(kind, tuple(sorted(target.items()))):
            lines.append(f"Example behaviour: {describe_target(self.scenario, example.target)}")
            lines.append(f"Example command: {example.text}")
        lines.append(f"Behaviour: {describe_target(self.scenario, target)}")
        lines.append("Commands:")
        return [{"role": "user", "content": "\n".join(lines)}]

    def tactic_prompt(self, tactic: str) -> list[dict]:
        examples = [r for r in self.records if r.tactic == tactic][: self.config.examples]
        lines = [
            "You are a football coach giving a 5-a-side team one brief instruction for a tactic.",
            f"Write {self.config.per_target} different one-sentence instructions for the tactic below, "
            "one per line, each starting with its number and a full stop.",
            "Vary length, word order and vocabulary; use football language.",
            f"Tactic: {tactic.replace('_', ' ')}: {TACTIC_DESCRIPTIONS[tactic]}.",
        ]
        lines += [f"Example: {r.text}" for r in examples]
        lines.append("Instructions:")
        return [{"role": "user", "content": "\n".join(lines)}]

    # ---------------------------------------------------------- generation
    def _next_id(self, prefix: str) -> str:
        taken = {r.id for r in self.records}
        number = 1
        while f"{prefix}-gen{number:03d}" in taken:
            number += 1
        return f"{prefix}-gen{number:03d}"

    def _screen(self, candidates: list[str], make: Callable[[str], Instruction], bounds: tuple[int, int],
                report: GenerationReport) -> None:
        for text in candidates:
            if len(report.accepted) >= self.config.per_target:
                return
            words = len(text.split())
            if not bounds[0] <= words <= bounds[1]:
                report.rejected["length"] += 1
                continue
            key = normalise_text(text)
            if not key or key in self._seen:
                report.rejected["duplicate"] += 1
                continue
            record = make(text)
            if self.checker is not None and not self.checker(record):
                report.rejected["label check"] += 1
                continue
            self._seen.add(key)
            self.records.append(record)
            report.accepted.append(record)

    def _run(self, messages: list[dict], make: Callable[[str], Instruction], bounds: tuple[int, int]) -> GenerationReport:
        report = GenerationReport()
        while len(report.accepted) < self.config.per_target and report.calls < self.config.max_calls:
            report.calls += 1
            try:
                answer = self.client.chat(messages, temperature=self.config.temperature, max_tokens=self.config.max_tokens)
            except LLMError:
                if report.calls >= self.config.max_calls:
                    raise
                continue
            if not isinstance(answer, str):
                raise LLMError(f"the LLM client returned {type(answer).__name__}, not text")
            self._screen(parse_lines(answer), make, bounds, report)
        return report

    def generate(self, kind: str, set_name: str, target: Mapping[str, float], form: str | None = None) -> GenerationReport:
        """New instructions of one type for one target; they are also added to ``records``.

        For ``unseen``, ``form`` (normal, short or long) says how they are
        written; the target must not be one that other types already use.
        """
        if kind not in TYPES:
            raise ValueError(f"unknown instruction type {kind!r}; choose from {', '.join(TYPES)}")
        if form is not None and form not in (NORMAL, SHORT, LONG):
            raise ValueError(f"form must be normal, short or long, got {form!r}")
        clean = validate_target(self.scenario, set_name, target)
        key = tuple(sorted(clean.items()))
        if kind == UNSEEN and any(r.type != UNSEEN and r.target_key == key for r in self.records):
            raise ValueError(f"target {clean} is already used by seen instructions; an unseen target must be held out")
        if kind != UNSEEN and any(r.type == UNSEEN and r.target_key == key for r in self.records):
            raise ValueError(f"target {clean} is held out as unseen; generate it only as type 'unseen'")
        bounds = WORD_BOUNDS[form or kind]

        def make(text: str) -> Instruction:
            return Instruction(self._next_id(kind), self.scenario, text, kind, set_name, dict(clean))

        return self._run(self.prompt(kind, set_name, clean, form), make, bounds)

    def generate_tactic(self, tactic: str) -> GenerationReport:
        """New 5v5 instructions for one tactic."""
        tactics = get_scenario(self.scenario).tactics
        if not tactics:
            raise ValueError(f"{self.scenario} has no tactics; its instructions name targets")
        if tactic not in tactics:
            raise ValueError(f"unknown tactic {tactic!r}; choose one of {', '.join(tactics)}")

        def make(text: str) -> Instruction:
            return Instruction(self._next_id(tactic), self.scenario, text, ABSTRACT, "tactics", {}, tactic)

        return self._run(self.tactic_prompt(tactic), make, WORD_BOUNDS[ABSTRACT])
