"""The match behind the coach console: one env and one policy, episodes played back to back on a thread.

:class:`LiveMatch` calls :func:`marl.play.play` episode after episode on its own
thread. Everything the page asks for is a hook of that loop or a command the
loop runs between two steps, so the env is only ever touched from the loop's
thread:

* :class:`Pacer` holds each step to the chosen speed (10 steps a second is real
  time in both families), blocks while paused, and stops the episode for a restart;
* one :class:`~lcmsp.instruct.InstructionHook` per controlled team swaps in the
  styles of translated instructions (translated on the controller's worker thread);
* one :class:`~lcmsp.instruct.SegmentMeter` per team measures the steps since its
  last style change, the page's live metrics;
* the match publishes a *frame* (scene, step, styles, metrics) after each step.

Readers (the web app's client tasks) only read the latest frame and the event
log; nothing the loop does waits for them, so a slow or closed browser tab
costs the match nothing.
"""

from __future__ import annotations

import collections
import json
import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from envs.scenarios import Scenario, get_scenario
from lcmsp import instruct as controls
from lcmsp.console.messages import (MAX_INSTRUCTION_CHARS, SPEEDS, UNPACED, Command, Instruct, MessageError, Pause,
                                    Restart, SetSpeed, SetStyle, merge_style)
from lcmsp.console.scene import scene_reader
from lcmsp.translator import Translator, style_to_degrees
from marl.play import Hook, play

_log = logging.getLogger(__name__)

STEPS_PER_SECOND = 10
"""Real time: one step of either family is 100 ms of game or traffic time."""
EVENT_HISTORY = 200
"""Events a newly opened tab is sent (the log's tail)."""
MAX_PENDING_INSTRUCTIONS = 3
"""Instructions a team may have waiting for the translator (an LLM takes seconds each)."""
METRICS_EVERY_S = 0.25
"""The live metrics are read at most this often (reading them costs the loop)."""


@dataclass
class LiveConfig:
    """How the live match starts."""

    seed: int = 0
    """Seed of the first episode; episode k plays seed + k."""
    speed: float | None = 1.0
    """A multiple of real time; None plays unpaced."""
    opponent: str | None = None
    """5v5's other team: ``builtin_ai`` (default) or ``policy`` (both teams controlled)."""
    deterministic: bool | None = None
    """True: the policy's most likely actions; False: sampled; None: as the policy file says."""
    max_instruction_chars: int = MAX_INSTRUCTION_CHARS


class Pacer(Hook):
    """Speed, pause and restart of the live match; ``idle(step)`` runs while it waits."""

    def __init__(self, speed: float | None, idle: Callable[[int], None]) -> None:
        self.speed = speed
        self.paused = False
        self._idle = idle
        self._restart = False
        self._stopping = False
        self._wake = threading.Event()
        self._next = 0.0

    def set_speed(self, speed: float | None) -> None:
        self.speed = speed
        self._next = 0.0
        self._wake.set()

    def set_paused(self, paused: bool) -> None:
        self.paused = paused
        self._next = 0.0
        self._wake.set()

    def restart(self) -> None:
        self._restart = True
        self._wake.set()

    def stop(self) -> None:
        self._stopping = True
        self._wake.set()

    @property
    def stopping(self) -> bool:
        return self._stopping

    def on_reset(self, env, observations, infos) -> None:
        self._restart = False
        self._next = 0.0

    def should_stop(self, step: int) -> bool:
        return self._restart or self._stopping

    def before_step(self, env, step: int, observations) -> None:
        while self.paused and not (self._restart or self._stopping):
            self._idle(step)
            self._wake.wait(0.05)
            self._wake.clear()
        if self.speed is None:
            return
        interval_s = 1.0 / (STEPS_PER_SECOND * self.speed)
        now = time.perf_counter()
        while now < self._next and not (self._restart or self._stopping or self.paused):
            self._wake.wait(self._next - now)
            self._wake.clear()
            now = time.perf_counter()
        self._next = max(self._next, now - interval_s) + interval_s


class LiveMatch:
    """A scenario played live by a policy, steered through :meth:`command` (see the module docstring)."""

    def __init__(self, scenario: Scenario | str, policy: Any, translator: Translator,
                 config: LiveConfig | None = None) -> None:
        self.scenario = get_scenario(scenario)
        self.spec = self.scenario.spec
        self.policy = policy
        self.translator = translator
        self.config = config or LiveConfig()
        self.version = int(getattr(policy, "env_version", 0))
        self._env_kwargs = self.scenario.env_kwargs(
            opponent=self.config.opponent or ("builtin_ai" if self.scenario.opponents else None))
        self.env: Any = None
        self.teams: tuple[str, ...] = ()
        self.controllers: dict[str, controls.InstructionController] = {}
        self.episode = 0
        self.step = 0
        """Steps played in the current episode."""
        self.steps_played = 0
        """Steps played since the match started, all episodes together."""
        self.pacer = Pacer(self.config.speed, self._idle)
        self._commands: queue.Queue[Command] = queue.Queue()
        self._submitted: dict[str, collections.deque] = {}
        self._meters: dict[str, controls.SegmentMeter] = {}
        self._segments: dict[str, int] = {}
        self._metrics: dict[str, dict[str, float]] = {}
        self._metrics_at = 0.0
        self._errors_seen: dict[str, int] = {}
        self._lock = threading.Lock()
        self._events: collections.deque[dict] = collections.deque(maxlen=EVENT_HISTORY)
        self._event_seq = 0
        self._frame: dict | None = None
        self._frame_seq = 0
        self._frame_text: tuple[int, str] = (-1, "")
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._read_scene: Callable[[Any], dict] | None = None
        self.meta: dict = {}

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout_s: float = 120.0) -> "LiveMatch":
        """Build the env on the loop's thread and start playing; returns once the first episode began."""
        if self._thread is not None:
            return self
        self._thread = threading.Thread(target=self._run, name="live-match", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError(f"the live match did not start within {timeout_s:.0f} s")
        if self._failure is not None:
            raise self._failure
        return self

    def stop(self, timeout_s: float = 10.0) -> None:
        """End the episode, stop the loop and close the env and the translators' threads."""
        self.pacer.stop()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # ------------------------------------------------------------------ commands (any thread)
    def command(self, command: Command) -> None:
        """Carry out a validated command: speed, pause and restart now, styles between two steps.

        A :class:`MessageError` refuses an instruction while the team has
        :data:`MAX_PENDING_INSTRUCTIONS` waiting for the translator.
        """
        if isinstance(command, SetSpeed):
            self.pacer.set_speed(command.speed)
        elif isinstance(command, Pause):
            self.pacer.set_paused(command.paused)
        elif isinstance(command, Restart):
            self.pacer.restart()
        elif isinstance(command, Instruct):
            with self._lock:
                if len(self._submitted[command.team]) >= MAX_PENDING_INSTRUCTIONS:
                    raise MessageError(f"{MAX_PENDING_INSTRUCTIONS} instructions for {command.team} are still being "
                                       "translated; send the next when they are applied", command.team)
                self._submitted[command.team].append((command.text, time.perf_counter()))
            self.controllers[command.team].submit(command.text, command.team)
        elif isinstance(command, SetStyle):
            self._commands.put(command)
        else:
            raise TypeError(f"not a console command: {command!r}")

    def style(self, team: str) -> dict[str, float]:
        """The style the env gives ``team``'s players now, read from the env itself."""
        agent = next(a for a in self.env.possible_agents if a == team or a.startswith(f"{team}_player_"))
        return self.spec.to_dict(self.env.style(agent))

    # ------------------------------------------------------------------ what readers see (any thread)
    def frame(self) -> tuple[int, dict | None]:
        """The latest frame and its number."""
        with self._lock:
            return self._frame_seq, self._frame

    def frame_text(self) -> tuple[int, str]:
        """The latest frame as JSON, serialized once for all readers."""
        seq, frame = self.frame()
        cached = self._frame_text
        if cached[0] != seq:
            cached = (seq, json.dumps(frame))
            self._frame_text = cached
        return cached

    def events_since(self, seq: int) -> list[dict]:
        """The events numbered above ``seq`` that are still kept (the log's tail for a new reader)."""
        with self._lock:
            return [event for event in self._events if event["seq"] > seq]

    # ------------------------------------------------------------------ the loop's thread
    def _run(self) -> None:
        try:
            self._setup()
        except BaseException as error:  # reported by start()
            self._failure = error
            self._ready.set()
            if self.env is not None:
                self.env.close()
            return
        hooks: list[Hook] = [self.pacer]
        hooks += [controls.InstructionHook(self.controllers[team], self._on_change(team)) for team in self.teams]
        hooks += list(self._meters.values())
        hooks.append(_Publisher(self))
        self._instruction_hooks = hooks[1:1 + len(self.teams)]
        try:
            while not self.pacer.stopping:
                options = {"styles": {team: self.controllers[team].style() for team in self.teams}}
                result = play(self.env, self.policy, hooks, seed=self.config.seed + self.episode, options=options,
                              deterministic=self.config.deterministic)
                self._event({"type": "episode", "episode": self.episode, "steps": result.steps,
                             "ended": result.ended, "returns": {k: round(v, 3) for k, v in result.returns.items()}})
                self.episode += 1
        except BaseException as error:
            _log.exception("the live match stopped")
            self._failure = error
            self._event({"type": "error", "team": None, "step": self.step, "message": f"the match stopped: {error}"})
        finally:
            self._ready.set()
            for controller in self.controllers.values():
                controller.close()
            self.env.close()

    def _setup(self) -> None:
        self.env = self.scenario.make_env(self.version, **self._env_kwargs)
        self._read_scene = scene_reader(self.env)
        self.teams = tuple(self.env.teams)
        for team in self.teams:
            self.controllers[team] = controls.InstructionController(
                self.translator, self.scenario.name, controls.env_applier(self.env), default_target=team)
            self._submitted[team] = collections.deque()
            self._meters[team] = controls.SegmentMeter(self.scenario.name, team)
            self._segments[team] = 0
            self._errors_seen[team] = 0
        self.meta = _meta(self)

    def _on_change(self, team: str) -> Callable[[int, list], None]:
        def on_change(step: int, changes: list[controls.StyleChange]) -> None:
            for change in changes:
                self._log_change(team, change)
            self._new_segment(team)

        return on_change

    def _new_segment(self, team: str) -> None:
        self._meters[team].start(self.env)
        self._segments[team] += 1
        self._metrics_at = 0.0

    def _log_change(self, team: str, change: controls.StyleChange) -> None:
        event = {"type": "style", "team": team, "episode": self.episode, "step": change.step,
                 "source": change.source, "style": self.spec.to_dict(change.style),
                 "degrees": style_to_degrees(self.spec, change.style)}
        if change.instruction is not None:
            event["instruction"] = change.instruction
            event["latency_ms"] = self._latency_ms(team, change.instruction)
        if change.translation is not None:
            event.update(translator=change.translation.translator, degrees=dict(change.translation.degrees),
                         reasoning=change.translation.reasoning, warnings=list(change.translation.warnings))
        self._event(event)

    def _latency_ms(self, team: str, instruction: str) -> float | None:
        with self._lock:
            pending = self._submitted[team]
            for index, (text, submitted_at) in enumerate(pending):
                if text == instruction:
                    del pending[index]
                    return round((time.perf_counter() - submitted_at) * 1000.0, 1)
        return None

    def _apply_commands(self, step: int) -> bool:
        applied = False
        while True:
            try:
                command = self._commands.get_nowait()
            except queue.Empty:
                return applied
            controller = self.controllers[command.team]
            style = merge_style(self.spec, controller.style(), command.values)
            change = controller.set_style(style, command.team, step)
            self._log_change(command.team, change)
            self._new_segment(command.team)
            applied = True

    def _check_errors(self, step: int) -> None:
        for team, controller in self.controllers.items():
            for instruction, error in controller.errors[self._errors_seen[team]:]:
                self._latency_ms(team, instruction)
                self._event({"type": "error", "team": team, "episode": self.episode, "step": step,
                             "instruction": instruction,
                             "message": f"{self.translator.name} could not translate {instruction!r}: {error}. "
                                        "The team keeps its style."})
            self._errors_seen[team] = len(controller.errors)

    def _between_steps(self, step: int) -> None:
        """Style commands and translation errors, before the instruction hooks swap in translations."""
        self._apply_commands(step)
        self._check_errors(step)

    def _idle(self, step: int) -> None:
        """While paused: styles still change at once, and the page sees them."""
        self._between_steps(step)
        for hook in self._instruction_hooks:
            hook.before_step(self.env, step, {})
        self._check_errors(step)
        self._publish(step, force_metrics=False)

    def _event(self, event: dict) -> None:
        with self._lock:
            self._event_seq += 1
            event["seq"] = self._event_seq
            self._events.append(event)

    def _publish(self, step: int, force_metrics: bool) -> None:
        now = time.perf_counter()
        if force_metrics or now - self._metrics_at >= METRICS_EVERY_S:
            self._metrics = {team: _rounded(meter.metrics()) for team, meter in self._meters.items()}
            self._metrics_at = now
        frame = {
            "type": "frame", "episode": self.episode, "step": step, "paused": self.pacer.paused,
            "speed": UNPACED if self.pacer.speed is None else self.pacer.speed,
            "scene": self._read_scene(self.env),
            "teams": {team: {"style": self.spec.to_dict(self.controllers[team].style()),
                             "segment": self._segments[team], "metrics": self._metrics.get(team, {})}
                      for team in self.teams},
        }
        with self._lock:
            self._frame_seq += 1
            self._frame = frame


class _Publisher(Hook):
    """Publishes a frame after each step, and applies style commands before it."""

    def __init__(self, match: LiveMatch) -> None:
        self.match = match

    def on_reset(self, env, observations, infos) -> None:
        self.match.step = 0
        self.match._publish(0, force_metrics=True)
        self.match._ready.set()

    def before_step(self, env, step: int, observations) -> None:
        # Runs last, after the instruction hooks: a slider moved meanwhile is applied before the policy acts.
        self.match._between_steps(step)

    def after_step(self, env, transition) -> None:
        self.match.step = transition.step
        self.match.steps_played += 1
        self.match._publish(transition.step, force_metrics=False)


def _rounded(metrics: Mapping[str, float]) -> dict[str, float]:
    return {name: round(float(value), 4) for name, value in metrics.items()}


def _meta(match: LiveMatch) -> dict:
    """What the page needs once: the spec, the teams, the indicators and the controls' choices."""
    spec, scenario = match.spec, match.scenario
    indicators: dict[str, dict] = {}
    for param in spec.params:
        indicator = scenario.indicators[param.name]
        entry = indicators.setdefault(indicator.metric, {"metric": indicator.metric, "label": indicator.label,
                                                         "unit": indicator.unit, "scale": indicator.scale,
                                                         "params": []})
        entry["params"].append(param.name)
    return {
        "type": "meta", "scenario": scenario.name, "version": match.version, "teams": list(match.teams),
        "translator": match.translator.name, "steps_per_second": STEPS_PER_SECOND,
        "max_steps": scenario.max_steps, "speeds": list(SPEEDS) + [UNPACED],
        "max_instruction_chars": match.config.max_instruction_chars,
        "params": [{"name": p.name, "kind": p.kind.value, "label": p.meta_behaviour, "description": p.description,
                    "low": p.low, "high": p.high} for p in spec.params],
        "floats": [p.name for p in spec.float_params],
        "groups": [{"name": g.name, "label": g.meta_behaviour, "options": list(g.options),
                    "option_labels": list(g.option_labels), "exclusive": g.exclusive} for g in spec.groups],
        "indicators": list(indicators.values()),
    }

