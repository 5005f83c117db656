"""Run-time instruction following (paper Figure 1): new instructions swap the style of a running episode.

:class:`InstructionController` holds the current style of each target and
hands a new style to the environment through an *applier*, a callable
``apply(target, style)``, so it knows nothing of env internals.
:func:`env_applier` adapts the ``set_style(target, style)`` of every scenario's
``ParallelEnv``, :func:`highway_applier` the gymnasium highway env's ``set_style(style)``.

Instructions arrive three ways:

* :meth:`InstructionController.instruct`: translate now and apply now;
* a timed script (:func:`parse_script`), applied by :meth:`InstructionController.on_step`
  at exactly the step it names, so a run is reproducible;
* live lines (:class:`LineReader`, e.g. stdin) through :meth:`InstructionController.submit`:
  they are translated on a worker thread, because an LLM takes a second or
  more, and swapped in at the next :meth:`~InstructionController.on_step`, so the
  episode keeps running with the old style meanwhile and the env is touched
  only from the loop's own thread.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Protocol, TextIO

import numpy as np

from envs.styles import StyleSpec, get_spec
from lcmsp.translator import Translation, Translator
from marl.play import Hook

_log = logging.getLogger(__name__)

StyleApplier = Callable[[str | None, np.ndarray], None]
"""``apply(target, style)``: give ``style`` to ``target`` (a team or agent name, or None)."""


class _FootballEnv(Protocol):
    def set_style(self, target: str, style: np.ndarray) -> None: ...


class _HighwayEnv(Protocol):
    def set_style(self, style: np.ndarray) -> None: ...


def env_applier(env: _FootballEnv) -> StyleApplier:
    """An applier for any scenario's ``ParallelEnv`` (``envs.scenarios``): ``env.set_style(target, style)``;
    a target (a team or agent name) is required."""

    def apply(target: str | None, style: np.ndarray) -> None:
        if target is None:
            raise ValueError("styles need a target (a team or agent name, 'ego' on highway); give default_target")
        env.set_style(target, style)

    return apply


def highway_applier(env: _HighwayEnv) -> StyleApplier:
    """An applier for the gymnasium highway env: ``env.set_style(style)``; there is one car, so no target."""

    def apply(target: str | None, style: np.ndarray) -> None:
        if target is not None:
            raise ValueError(f"highway has a single car; target {target!r} makes no sense there")
        env.set_style(style)

    return apply


# -------------------------------------------------------------------- script
@dataclass(frozen=True)
class ScriptEntry:
    """One timed instruction: at env step ``step``, ``target`` gets ``instruction``."""

    step: int
    instruction: str
    target: str | None = None


def parse_script(text: str, source: str = "script") -> list[ScriptEntry]:
    """Parse a timed script; entries come back sorted by step (stable).

    Each non-blank line not starting with ``#`` is one of:

    * ``STEP<TAB>instruction``, or ``STEP<TAB>TARGET<TAB>instruction``;
    * ``STEP instruction`` (whitespace after the step; no target);
    * a JSON object ``{"step": 120, "instruction": "...", "target": "left"}``.
    """
    entries: list[ScriptEntry] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        where = f"{source} line {number}"
        if stripped.startswith("{"):
            entries.append(_json_entry(stripped, where))
            continue
        if "\t" in line:
            fields = [f.strip() for f in line.strip("\r\n").split("\t")]
            if len(fields) == 2:
                step_text, target, instruction = fields[0], None, fields[1]
            elif len(fields) == 3:
                step_text, target, instruction = fields
            else:
                raise ValueError(f"{where}: expected STEP<TAB>instruction or STEP<TAB>TARGET<TAB>instruction, got {len(fields)} fields")
        else:
            step_text, _, instruction = stripped.partition(" ")
            target = None
        entries.append(_entry(step_text, instruction, target or None, where))
    return sorted(entries, key=lambda entry: entry.step)


def _json_entry(line: str, where: str) -> ScriptEntry:
    try:
        item = json.loads(line)
    except json.JSONDecodeError as error:
        raise ValueError(f"{where}: not valid JSON ({error.msg})") from None
    if not isinstance(item, dict) or "step" not in item or "instruction" not in item:
        raise ValueError(f'{where}: a JSON line needs "step" and "instruction"')
    target = item.get("target")
    if target is not None and not isinstance(target, str):
        raise ValueError(f"{where}: target must be a string, got {target!r}")
    return _entry(item["step"], item["instruction"], target, where)


def _entry(step: object, instruction: object, target: str | None, where: str) -> ScriptEntry:
    if isinstance(step, bool) or not (isinstance(step, int) or (isinstance(step, str) and step.strip().isdigit())):
        raise ValueError(f"{where}: step {step!r} is not a whole number of env steps (0 or more)")
    if not isinstance(instruction, str) or not instruction.strip():
        raise ValueError(f"{where}: the instruction is empty")
    return ScriptEntry(int(step), instruction.strip(), target)


def load_script(path: str | Path) -> list[ScriptEntry]:
    """:func:`parse_script` on a file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ValueError(f"cannot read instruction script {path}: {error.strerror}") from None
    return parse_script(text, source=str(path))


def parse_live_line(line: str) -> tuple[str | None, str] | None:
    """A live input line as ``(target, instruction)``; ``@TARGET instruction`` names a target.

    Blank lines and ``#`` comments give None.
    """
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    if text.startswith("@"):
        target, _, instruction = text[1:].partition(" ")
        if not target or not instruction.strip():
            raise ValueError(f"live line {text!r}: write '@TARGET instruction'")
        return target, instruction.strip()
    return None, text


# ----------------------------------------------------------------- controller
@dataclass
class StyleChange:
    """A style that was swapped in, and why."""

    step: int | None
    target: str | None
    style: np.ndarray
    instruction: str | None = None
    translation: Translation | None = None
    source: str = "instruction"
    """``instruction``, ``script``, ``live`` or ``manual``."""


@dataclass
class _Pending:
    target: str | None
    instruction: str
    source: str
    translation: Translation | None = None
    error: Exception | None = None


class InstructionController:
    """The current style of each target, changed by instructions while an episode runs."""

    def __init__(
        self,
        translator: Translator,
        scenario: str,
        apply: StyleApplier,
        *,
        default_target: str | None = None,
        initial_style: np.ndarray | None = None,
        script: Iterable[ScriptEntry] = (),
    ) -> None:
        self.translator = translator
        self.scenario = scenario
        self.spec: StyleSpec = get_spec(scenario)
        self.apply = apply
        self.default_target = default_target
        self._initial = self.spec.validate(initial_style) if initial_style is not None else self.spec.neutral()
        self._styles: dict[str | None, np.ndarray] = {}
        self.history: list[StyleChange] = []
        self.errors: list[tuple[str, Exception]] = []
        """Live instructions that could not be translated, with the error; the style stayed as it was."""
        self._script = sorted(script, key=lambda entry: entry.step)
        self._script_index = 0
        self._requests: queue.Queue[_Pending | None] = queue.Queue()
        self._done: queue.Queue[_Pending] = queue.Queue()
        self._worker: threading.Thread | None = None

    # ------------------------------------------------------------- queries
    def style(self, target: str | None = None) -> np.ndarray:
        """The style ``target`` has now (the initial style until one is set)."""
        return self._styles.get(self._target(target), self._initial).copy()

    def _target(self, target: str | None) -> str | None:
        return target if target is not None else self.default_target

    # -------------------------------------------------------------- changes
    def start_episode(self) -> None:
        """Give every target its current style again, e.g. after ``env.reset()`` made fresh agents."""
        for target in self._styles or {self.default_target: self._initial}:
            self.apply(target, self.style(target))

    def set_style(self, style: np.ndarray, target: str | None = None, step: int | None = None) -> StyleChange:
        """Swap in a style by hand (the paper's manual adjustment after reading the degree table)."""
        return self._swap(step, target, self.spec.coerce(style), None, None, "manual")

    def instruct(self, instruction: str, target: str | None = None, step: int | None = None) -> StyleChange:
        """Translate ``instruction`` now and swap its style in; translation errors propagate."""
        translation = self.translator.translate(self.scenario, instruction)
        return self._swap(step, target, translation.style, instruction, translation, "instruction")

    def submit(self, instruction: str, target: str | None = None, source: str = "live") -> None:
        """Queue ``instruction`` for translation on a worker thread; :meth:`on_step` swaps it in."""
        if self._worker is None:
            self._worker = threading.Thread(target=self._translate_loop, name="instruction-translator", daemon=True)
            self._worker.start()
        self._requests.put(_Pending(target, instruction, source))

    def load_script(self, entries: Iterable[ScriptEntry]) -> None:
        """Replace the timed script; entries whose step has passed are applied at the next :meth:`on_step`."""
        self._script = sorted(entries, key=lambda entry: entry.step)
        self._script_index = 0

    def on_step(self, step: int) -> list[StyleChange]:
        """Call once per env step, before acting: applies script entries due by ``step`` and finished live ones."""
        changes = []
        while self._script_index < len(self._script) and self._script[self._script_index].step <= step:
            entry = self._script[self._script_index]
            self._script_index += 1
            translation = self.translator.translate(self.scenario, entry.instruction)
            changes.append(self._swap(step, entry.target, translation.style, entry.instruction, translation, "script"))
        while True:
            try:
                pending = self._done.get_nowait()
            except queue.Empty:
                break
            if pending.error is not None:
                _log.warning("instruction %r not applied: %s", pending.instruction, pending.error)
                self.errors.append((pending.instruction, pending.error))
                continue
            translation = pending.translation
            changes.append(self._swap(step, pending.target, translation.style, pending.instruction, translation, pending.source))
        return changes

    def wait_idle(self, timeout_s: float | None = None) -> bool:
        """Block until every submitted instruction is translated; True if done within ``timeout_s``."""
        if self._worker is None:
            return True
        finished = threading.Event()

        def _join() -> None:
            self._requests.join()
            finished.set()

        threading.Thread(target=_join, daemon=True).start()
        return finished.wait(timeout_s)

    def close(self) -> None:
        """Stop the worker thread (pending live instructions are dropped)."""
        if self._worker is not None:
            self._requests.put(None)
            self._worker.join(timeout=5)
            self._worker = None

    def _translate_loop(self) -> None:
        while True:
            pending = self._requests.get()
            try:
                if pending is None:
                    return
                try:
                    pending.translation = self.translator.translate(self.scenario, pending.instruction)
                except Exception as error:  # reported by on_step; a bad line must not kill the worker
                    pending.error = error
                self._done.put(pending)
            finally:
                self._requests.task_done()

    def _swap(
        self,
        step: int | None,
        target: str | None,
        style: np.ndarray,
        instruction: str | None,
        translation: Translation | None,
        source: str,
    ) -> StyleChange:
        target = self._target(target)
        style = self.spec.validate(style)
        self.apply(target, style)
        self._styles[target] = style
        change = StyleChange(step, target, style.copy(), instruction, translation, source)
        self.history.append(change)
        _log.info("step %s: %s style for %s from %r", step, source, target, instruction)
        return change


class LineReader:
    """Reads instructions from a text stream (stdin) on a thread and submits them to a controller."""

    def __init__(self, stream: TextIO, controller: InstructionController, on_error: Callable[[str], None] | None = None) -> None:
        self.stream = stream
        self.controller = controller
        self.on_error = on_error or (lambda message: _log.warning("%s", message))
        self.finished = threading.Event()
        """Set when the stream ends."""
        self._thread = threading.Thread(target=self._read, name="instruction-reader", daemon=True)

    def start(self) -> "LineReader":
        self._thread.start()
        return self

    def _read(self) -> None:
        try:
            for line in self.stream:
                try:
                    parsed = parse_live_line(line)
                except ValueError as error:
                    self.on_error(str(error))
                    continue
                if parsed is not None:
                    target, instruction = parsed
                    self.controller.submit(instruction, target)
        finally:
            self.finished.set()


# ------------------------------------------------------------------ episode hooks
class InstructionHook(Hook):
    """Swaps in the styles of arriving instructions before each step (a :class:`marl.play.Hook`).

    At reset every target gets its current style again; ``on_change(step, changes)``
    hears of every swap, before the policy acts on the new style.
    """

    def __init__(self, controller: InstructionController,
                 on_change: Callable[[int, list[StyleChange]], None] | None = None) -> None:
        self.controller = controller
        self.on_change = on_change

    def on_reset(self, env, observations, infos) -> None:
        self.controller.start_episode()

    def before_step(self, env, step: int, observations) -> None:
        changes = self.controller.on_step(step)
        if changes and self.on_change is not None:
            self.on_change(step, changes)


class SegmentMeter(Hook):
    """The metrics of the steps since the last style change, read from the env's own stats.

    ``segment()`` measures the current segment; ``start(env)`` begins a new one
    (an :class:`InstructionHook`'s ``on_change`` calls it).
    """

    def __init__(self, scenario: str, team: str | None = None) -> None:
        from envs.scenarios import get_scenario

        self.scenario = get_scenario(scenario)
        self.team = team or self.scenario.learner_team
        self.steps, self.reward = 0, 0.0
        self._env, self._mark = None, None

    def start(self, env) -> None:
        self._env, self._mark = env, self.scenario.mark(env, self.team)
        self.steps, self.reward = 0, 0.0

    def on_reset(self, env, observations, infos) -> None:
        self.start(env)

    def after_step(self, env, transition) -> None:
        self.steps += 1
        rewards = transition.rewards
        self.reward += sum(rewards.values()) / max(len(rewards), 1)

    def metrics(self) -> dict[str, float]:
        """The scenario's metrics of the current segment's steps."""
        return self.scenario.metrics(self.scenario.stats_since(self._env, self._mark, self.team))

