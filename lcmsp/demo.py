"""The main job: instructions in, a trained policy changing its style out.

:func:`run_demo` translates a few instructions (TALAR offline, or DTP when an
LLM is configured), plays the scenario's shipped policy under each translated
style, and judges every episode with the success criteria of the instruction
(paper D.1, Table 10). The first episode of each instruction is drawn to a
replay.

An instruction taken from the scenario's dataset is judged against its
*label*, so a wrong translation shows up as a failure. Free text has no label;
it is judged against what its translation asks for (the Bool parameters it
switches on and the Float parameters it sets to 0 or 1).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from envs.scenarios import get_scenario, scenario_names
from envs.styles import StyleKind, StyleSpec, get_spec
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRecord, EpisodeRunner, RunConfig, episode_seed
from lcmsp.evaluation.metrics import flat_metrics, indicator, judge, succeeded
from lcmsp.translator import NO_PREFERENCE, Translation, Translator
from marl.shipped import shipped_policy

DEFAULT_SCENARIO = "grf-single-player"


def demo_scenarios() -> tuple[str, ...]:
    """The scenarios the demo plays: those with a demo setup (and success criteria to judge by)."""
    return scenario_names(lambda s: s.demo is not None and s.has_criteria)


@dataclass
class DemoInstruction:
    """One instruction of the demo and what happened under it."""

    text: str
    target: dict[str, float]
    """What its episodes are judged against."""
    label_style: np.ndarray | None
    """The dataset label's full style, or None for free text (judged against its translation)."""
    translation: Translation
    records: list[EpisodeRecord] = field(default_factory=list)
    replay: Path | None = None

    @property
    def labelled(self) -> bool:
        return self.label_style is not None

    def translation_matches_label(self) -> bool | None:
        """Exact match of the translated style and the label's (None without a label)."""
        from lcmsp.evaluation.alignment import exact_match

        if self.label_style is None:
            return None
        return exact_match(get_spec(self.translation.scenario), self.translation.style, self.label_style)

    def verdicts(self, scenario: str) -> list[dict[str, bool]]:
        return [judge(scenario, self.target, r.stats) for r in self.records]

    def successes(self, scenario: str) -> list[bool]:
        return [succeeded(scenario, self.target, r.stats) for r in self.records]


def default_checkpoint(scenario: str) -> Path:
    """The shipped policy of a scenario (:func:`marl.shipped.shipped_policy`; raises naming where it looked)."""
    return shipped_policy(scenario)


def target_from_style(spec: StyleSpec, style: np.ndarray) -> dict[str, float]:
    """What a style asks for: Bool parameters switched on, Float parameters at 0 or 1."""
    target: dict[str, float] = {}
    for param, value in zip(spec.params, np.asarray(style, dtype=float)):
        if param.kind is StyleKind.BOOL and value >= 0.5:
            target[param.name] = 1.0
        elif param.kind is StyleKind.FLOAT and value in (0.0, 1.0):
            target[param.name] = float(value)
    return target


def resolve_instructions(scenario: str, given: Sequence[str]) -> list[tuple[str, Any]]:
    """``(text, dataset Instruction or None)`` for each instruction.

    A dataset id (``normal-034``) or a dataset instruction's text brings its
    label. Without instructions, the scenario's demo instructions (``Scenario.demo``) are used.
    """
    from lcmsp.instructions import load_instructions, normalise_text

    records = load_instructions(scenario)
    by_id = {record.id: record for record in records}
    by_text = {normalise_text(record.text): record for record in records}
    out = []
    for item in given or get_scenario(scenario).demo.instructions:
        text = item.strip()
        if not text:
            raise ValueError("an instruction is empty; give some text or a dataset id such as normal-034")
        record = by_id.get(text) or by_text.get(normalise_text(text))
        if record is None and re.fullmatch(r"[a-z]+-\d{3}", text):
            raise ValueError(f"no instruction {text!r} in the {scenario} dataset (ids look like normal-034)")
        out.append((record.text if record else text, record))
    return out


def run_demo(
    scenario: str,
    translator: Translator,
    instructions: Sequence[str] = (),
    checkpoint: str | Path | None = None,
    episodes: int = 2,
    seed: int = 0,
    out_dir: str | Path | None = "runs/demo",
    max_steps: int | None = None,
    replay_every: int = 2,
    on_episode: Callable[[DemoInstruction, EpisodeRecord], None] | None = None,
) -> list[DemoInstruction]:
    """Translate, play and judge each instruction; replays go to ``out_dir/replays`` (None: no replays)."""
    if scenario not in demo_scenarios():
        raise ValueError(f"the demo runs {', '.join(demo_scenarios())}, not {scenario!r} "
                         "(5v5 tactics have no success criteria)")
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    spec = get_spec(scenario)
    policy = str(checkpoint if checkpoint is not None else shipped_policy(scenario))
    if policy != "random" and not Path(policy).exists():
        raise ValueError(f"no trained policy at {policy}; train one (scripts/train_football.sh, "
                         "scripts/train_highway.sh) or pass --checkpoint random")
    items = []
    for text, record in resolve_instructions(scenario, instructions):
        translation = translator.translate(scenario, text)
        target = dict(record.target) if record is not None else target_from_style(spec, translation.style)
        if not target:
            raise ValueError(f"{text!r} was translated to no preference at all, so nothing can be judged; "
                             "rephrase it or name a behaviour")
        items.append(DemoInstruction(text, target, record.style() if record is not None else None, translation))

    runner = EpisodeRunner(RunConfig(policy=policy, max_steps=max_steps), render=out_dir is not None, render_width=480)
    try:
        for number, item in enumerate(items, start=1):
            for episode in range(episodes):
                job = EpisodeJob(index=len(item.records), scenario=scenario, study="demo",
                                 style=tuple(float(v) for v in item.translation.style), seed=seed, episode=episode,
                                 env_seed=episode_seed(seed, item.text, episode), target=item.target)
                recorder = None
                if out_dir is not None and episode == 0:
                    from lcmsp.evaluation.replay import ReplayRecorder, caption_text

                    recorder = ReplayRecorder(caption_text(item.text, item.translation.style_dict()),
                                              every=replay_every)
                record = runner.run(job, hook=recorder)
                item.records.append(record)
                if recorder is not None:
                    from lcmsp.evaluation.replay import write_video

                    slug = re.sub(r"[^a-z0-9]+", "-", item.text.lower()).strip("-")[:40]
                    item.replay = write_video(recorder.frames, Path(out_dir) / "replays" / f"{number}-{slug}.gif",
                                              fps=10.0 / replay_every)
                if on_episode is not None:
                    on_episode(item, record)
    finally:
        runner.close()
    return items


# ------------------------------------------------------------------ report
def degree_cells(spec: StyleSpec, translation: Translation) -> dict[str, str]:
    """The degree table as short cells: Float degrees as 0.0-1.0, option groups by the chosen option's label."""
    cells = {}
    for param in spec.float_params:
        cells[param.name] = f"{translation.style[spec.index(param.name)]:.1f}"
    for group in spec.groups:
        choice = translation.degrees.get(group.name, NO_PREFERENCE)
        on = [label for name, label in zip(group.options, group.option_labels)
              if translation.style[spec.index(name)] >= 0.5]
        cells[group.name] = ", ".join(on) if on else ("-" if choice == NO_PREFERENCE else "?")
    return cells


def style_table(spec: StyleSpec, items: Sequence[DemoInstruction]) -> str:
    """A plain-text table: one row per instruction, one column per degree-table entry."""
    columns = [p.name for p in spec.float_params] + [g.name for g in spec.groups]
    rows = [[str(n), item.text if len(item.text) <= 48 else item.text[:45] + "..."]
            + list(degree_cells(spec, item.translation).values()) for n, item in enumerate(items, start=1)]
    header = ["#", "instruction", *columns]
    widths = [max(len(header[i]), *(len(row[i]) for row in rows)) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(header, widths)),
             "  ".join("-" * width for width in widths)]
    lines += ["  ".join(cell.ljust(width) for cell, width in zip(row, widths)) for row in rows]
    return "\n".join(lines)


def shown_metrics(scenario: str, item: DemoInstruction, record: EpisodeRecord) -> dict[str, float]:
    """The metrics worth printing for one episode: the targeted parameters' indicators and a few basics."""
    metrics = flat_metrics(scenario, record.stats)
    names = list(get_scenario(scenario).demo.metrics)
    for param in item.target:
        metric = indicator(scenario, param).metric
        if metric not in names:
            names.append(metric)
    return {name: metrics[name] for name in names if name in metrics}


def summary(scenario: str, items: Sequence[DemoInstruction]) -> dict[str, Any]:
    """Everything the demo measured, as JSON."""
    return {
        "scenario": scenario,
        "instructions": [{
            "instruction": item.text, "target": item.target, "labelled": item.labelled,
            "translator": item.translation.translator, "style": item.translation.style_dict(),
            "translation_matches_label": item.translation_matches_label(),
            "episodes": [{"env_seed": r.job.env_seed, "steps": r.steps, "side": r.side,
                          "metrics": shown_metrics(scenario, item, r), "verdicts": v, "success": s}
                         for r, v, s in zip(item.records, item.verdicts(scenario), item.successes(scenario))],
            "success_rate": float(np.mean(item.successes(scenario))) if item.records else None,
            "replay": str(item.replay) if item.replay else None,
        } for item in items],
    }
