"""A study end to end: translate, play, save the raw results, write the report.

:class:`StudyConfig` is filled once (by the CLI or a script) and
:func:`run_study` does the rest. Studies:

| study | what it runs | tables |
|---|---|---|
| ``alignment`` | translations only | Table 2 alignment, Figure 11 (Figure 12 for 5v5) |
| ``execution`` | translations, then K episodes per instruction and seed | Table 2, Figure 4 (Figure 5 for 5v5) |
| ``indicators`` | one parameter at 0 / 0.5 / 1, the rest random | Table 3 |
| ``combinations`` | every labelled target at its full style | Table 11 |
| ``extremes`` | one parameter at an extreme from the baseline | Table 12 |
| ``sweep`` | Float parameters from 0 to 1 | Figure 13 |
| ``controllability`` | every parameter at each setting, the rest random | which styles act |
| ``replay`` | one episode, recorded | Figure 6 |

``lcmsp compare`` is ``execution`` (or ``alignment`` with no episodes) for
several translators at once, on the same instructions and episode seeds.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from envs.scenarios import get_scenario
from envs.styles import get_spec
from lcmsp.evaluation import controllability, execution, style_eval
from lcmsp.evaluation.alignment import TranslationRecord, translate_instructions
from lcmsp.evaluation.episodes import EpisodeJob, EpisodeRunner, RunConfig, episode_seed
from lcmsp.evaluation.report import Results, save_results, write_report
from lcmsp.evaluation.workers import run_jobs
from lcmsp.instructions import ABSTRACT, Instruction, low_level_scenarios, load_instructions, split

TRANSLATION_STUDIES = ("alignment", "execution")
STYLE_STUDIES = ("indicators", "combinations", "extremes", "sweep", "controllability")
STUDIES = (*TRANSLATION_STUDIES, *STYLE_STUDIES, "replay")


@dataclass
class StudyConfig:
    """Everything one study needs, checked up front by :meth:`check`."""

    study: str
    """One of :data:`STUDIES`."""
    scenario: str
    """A registered scenario's name (``envs.scenarios``)."""
    translators: Sequence[str] = ()
    """Translator labels, e.g. ``dtp``, ``talar``, ``dtp:ollama:llama3.1:8b``."""
    translator_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Per label, the options passed to :func:`lcmsp.translator.make_translator`."""
    types: Sequence[str] | None = None
    """Instruction types to use (default: all of the scenario's)."""
    max_instructions: int | None = None
    """At most this many instructions per type (per tactic in 5v5): a fixed sample, seed 0, in dataset order."""
    instructions_path: str | None = None
    """Another instruction file in the dataset format."""
    held_out: bool = False
    """Only the test part of the paper's split (D.3; seed 0, 80% of each type to training): the
    instructions the shipped TALAR models never saw. Applied before ``max_instructions``."""
    repeats: int = 1
    """Translations of each instruction (Figure 12 uses 10, with the cache off)."""
    episodes: int = 1
    """Episodes per instruction / setting / target and seed; 0 in a translation study skips playing."""
    seeds: Sequence[int] = (0,)
    params: Sequence[str] | None = None
    """Style parameters for indicators / sweep / controllability (default: all that apply); the extremes
    study's rows (``baseline``: the baseline style's own)."""
    step: float = 0.05
    """Sweep step."""
    run: RunConfig = field(default_factory=RunConfig)
    workers: int = 1
    progress: bool = True
    instruction: str | None = None
    """Replay: the instruction to translate (with the first translator) ..."""
    style: Mapping[str, float] | None = None
    """... or the style to play (missing parameters neutral)."""
    replay_format: str = "gif"
    replay_every: int = 1
    """Replay: keep one frame every this many steps."""
    replay_width: int = 640
    command: str = ""
    """The command line, for the report header."""

    def check(self) -> None:
        """Fail with one sentence before anything runs."""
        if self.study not in STUDIES:
            raise ValueError(f"unknown study {self.study!r}; choose one of {', '.join(STUDIES)}")
        get_spec(self.scenario)
        if self.study in TRANSLATION_STUDIES and not self.translators:
            raise ValueError(f"the {self.study} study needs at least one translator")
        if len(set(self.translators)) != len(self.translators):
            raise ValueError(f"translators repeat: {', '.join(self.translators)}")
        if self.episodes < 0 or (self.episodes == 0 and self.study not in TRANSLATION_STUDIES):
            raise ValueError(f"episodes must be at least 1 for {self.study}, got {self.episodes}")
        if not self.seeds:
            raise ValueError("give at least one seed")
        if self.repeats < 1:
            raise ValueError(f"repeats must be at least 1, got {self.repeats}")
        if self.max_instructions is not None and self.max_instructions < 1:
            raise ValueError(f"max instructions must be at least 1, got {self.max_instructions}")
        if self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")
        if self.study == "combinations" and not get_scenario(self.scenario).combination_sets:
            raise ValueError(f"{self.scenario} has no combination sets; Table 11 covers "
                             f"{', '.join(low_level_scenarios())}")
        if self.study == "replay":
            if (self.instruction is None) == (self.style is None):
                raise ValueError("a replay needs either an instruction (with a translator) or a style")
            if self.instruction is not None and not self.translators:
                raise ValueError("translating the replay's instruction needs a translator")
            if self.replay_format not in ("gif", "mp4"):
                raise ValueError(f"replay format must be gif or mp4, got {self.replay_format!r}")

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("translator_options")
        data["run"] = asdict(self.run)
        data["seeds"] = list(self.seeds)
        # flat copies for the report header
        data.update({"policy": self.run.policy, "max_steps": self.run.max_steps, "acting": self._acting(),
                     "teacher_settings": self._teacher_settings(),
                     "opponent": self.run.opponent if get_scenario(self.scenario).opponents else None,
                     "llm": [opts.get("llm") for opts in self.translator_options.values() if opts.get("llm")]})
        return data

    def _teacher_settings(self) -> str | None:
        """The teacher variant played (``$LCMSP_TEACHER_SETTINGS``), for the report header."""
        from marl.imitation import teacher_settings_from_env

        if self.run.policy != "teacher":
            return None
        settings = teacher_settings_from_env()
        return json.dumps(settings, sort_keys=True) if settings else None

    def _acting(self) -> str | None:
        """How the episodes' actions are chosen, for the report header (None for a study that plays none)."""
        from marl.policy import acting_of

        if self.episodes == 0:
            return None
        try:
            acting = acting_of(self.run.policy, self.run.deterministic)
        except (OSError, ValueError):  # a policy that cannot be read fails the study itself, with its own message
            return None
        from_file = self.run.deterministic is None and self.run.policy not in ("random", "teacher")
        return f"{acting} (the policy's own)" if from_file else acting


def select_instructions(config: StudyConfig) -> list[Instruction]:
    """The study's instructions: its types, at most ``max_instructions`` per type (or tactic)."""
    types = config.types
    tactics = bool(get_scenario(config.scenario).tactics)
    if tactics:
        if types and set(types) != {ABSTRACT}:
            raise ValueError(f"5v5 instructions are all of type {ABSTRACT!r} (tactics); drop --types")
        types = None
    if config.held_out:
        if tactics:
            raise ValueError("5v5 tactic instructions have no train/test split; drop --held-out")
        # The split is of the whole dataset (as TALAR was trained); the types are chosen from its test part.
        held_out = split(load_instructions(config.scenario, path=config.instructions_path)).test
        records = [r for r in held_out if types is None or r.type in types]
    else:
        records = load_instructions(config.scenario, types=types, path=config.instructions_path)
    if not records:
        raise ValueError(f"no {config.scenario} instructions of type(s) {', '.join(types or [])}")
    if config.max_instructions is None:
        return records
    rng = np.random.default_rng(0)
    chosen: list[Instruction] = []
    groups = dict.fromkeys(r.tactic or r.type for r in records)
    for group in groups:
        members = [i for i, r in enumerate(records) if (r.tactic or r.type) == group]
        if len(members) > config.max_instructions:
            members = sorted(rng.choice(members, config.max_instructions, replace=False).tolist())
        chosen += [records[i] for i in members]
    return sorted(chosen, key=records.index)


def build_translators(
    scenario: str, labels: Sequence[str], options: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """Translators by label; the label's part before ``:`` names the kind (``dtp``, ``talar``)."""
    from lcmsp.translator import make_translator

    built = {}
    for label in labels:
        kind = label.split(":", 1)[0]
        try:
            built[label] = make_translator(kind, scenario=scenario, **dict(options.get(label, {})))
        except ModuleNotFoundError as error:
            raise ValueError(f"translator {label!r} is not available ({error})") from None
    return built


def run_study(config: StudyConfig, folder: str | Path) -> list[Path]:
    """Run a study, save its raw results under ``folder`` and write its report; returns the files written."""
    config.check()
    if config.run.policy != "random" and config.episodes:
        from marl.policy import load_policy

        load_policy(config.run.policy, config.scenario)  # a wrong path or scenario fails before any translation
    folder = Path(folder)
    started = time.time()
    results = Results(config={**config.to_json(), "started": datetime.now(timezone.utc).isoformat(timespec="seconds")})
    replay_files: list[Path] = []
    if config.study in TRANSLATION_STUDIES:
        results.translations = _translate(config, select_instructions(config))
        if config.study == "execution" and config.episodes:
            jobs = execution.execution_jobs(results.translations, config.episodes, config.seeds)
            results.episodes = run_jobs(jobs, config.run, config.workers, config.progress)
    elif config.study == "replay":
        replay_files = _replay(config, folder, results)
    else:
        jobs = _style_jobs(config)
        results.episodes = run_jobs(jobs, config.run, config.workers, config.progress, description=config.study)
    results.config["elapsed_s"] = round(time.time() - started, 1)
    save_results(folder, results)
    return replay_files + write_report(folder)


def _translate(config: StudyConfig, instructions: Sequence[Instruction]) -> list[TranslationRecord]:
    from lcmsp.llm.base import LLMError

    records: list[TranslationRecord] = []
    for label, translator in build_translators(config.scenario, config.translators, config.translator_options).items():
        records += translate_instructions(translator, label, instructions, config.repeats, config.progress,
                                          errors=(LLMError,))
    return records


def _style_jobs(config: StudyConfig) -> list[EpisodeJob]:
    if config.study == "indicators":
        return style_eval.indicator_jobs(config.scenario, config.episodes, config.seeds, config.params)
    if config.study == "combinations":
        instructions = load_instructions(config.scenario, path=config.instructions_path)
        return style_eval.combination_jobs(config.scenario, instructions, config.episodes, config.seeds)
    if config.study == "controllability":
        return controllability.controllability_jobs(config.scenario, config.episodes, config.seeds, config.params)
    if config.study == "extremes":
        return style_eval.extreme_jobs(config.scenario, config.episodes, config.seeds, config.params)
    return style_eval.sweep_jobs(config.scenario, config.episodes, config.seeds, config.params, config.step)


def _replay(config: StudyConfig, folder: Path, results: Results) -> list[Path]:
    """Play one episode per seed, recording it; the episodes also go into the raw results."""
    from lcmsp.evaluation.replay import ReplayRecorder, caption_text, write_video

    spec = get_spec(config.scenario)
    if config.instruction is not None:
        label = config.translators[0]
        translator = build_translators(config.scenario, [label], config.translator_options)[label]
        translation = translator.translate(config.scenario, config.instruction)
        style = spec.validate(translation.style)
        tags: dict[str, Any] = {"translator": label, "instruction": config.instruction}
    else:
        style = spec.coerce(dict(config.style or {}))
        tags = {}
    caption = caption_text(config.instruction, spec.to_dict(style))
    results.config["replay_caption"] = caption
    runner = EpisodeRunner(config.run, render=True, render_width=config.replay_width)
    files = []
    try:
        for number, seed in enumerate(config.seeds):
            job = EpisodeJob(index=number, scenario=config.scenario, study="replay", style=tuple(float(v) for v in style),
                             seed=int(seed), episode=0, env_seed=episode_seed(seed, "replay", 0), tags=tags)
            recorder = ReplayRecorder(caption, every=config.replay_every)
            results.episodes.append(runner.run(job, hook=recorder))
            files.append(write_video(recorder.frames, folder / "replays" / f"seed{seed}.{config.replay_format}",
                                     fps=10.0 / config.replay_every))
    finally:
        runner.close()
    return files

