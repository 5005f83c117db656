"""`lcmsp evaluate STUDY`: one evaluation of the paper (alignment, execution, Tables 3, 11, 12, Figure 13, replays).

Writes a report folder (``--out``): ``summary.md``, ``tables/*.csv|json``,
``plots/*.png``, ``raw/`` and, for replays, ``replays/``. ``lcmsp evaluate
--from-results DIR`` regenerates the report of a folder from its ``raw/``
without playing an episode. See docs/evaluation.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

HELP = "evaluate translators and multi-style policies; write a report folder (tables, plots, summary)"

from lcmsp.commands import add_acting_options, add_dtp_options, add_scenario_option
from lcmsp.evaluation.studies import STUDIES


def _int_list(text: str) -> list[int]:
    try:
        values = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("give at least one value")
    return values


def name_list(text: str) -> list[str]:
    values = [item.strip() for item in text.split(",") if item.strip()]
    if not values:
        raise argparse.ArgumentTypeError("give at least one name")
    return values


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by `evaluate` and `compare`."""
    add_scenario_option(parser)
    parser.add_argument("--out", metavar="DIR", help="report folder (default reports/STUDY-SCENARIO-TIME)")
    parser.add_argument("--overwrite", action="store_true", help="write into a non-empty --out folder")
    parser.add_argument("--from-results", metavar="DIR",
                        help="regenerate the report of DIR from its raw/ results; nothing is run")
    play = parser.add_argument_group("episodes")
    play.add_argument("--policy", default="random", metavar="PATH_OR_random",
                      help="a checkpoint written by lcmsp train or lcmsp imitate, random (default), or teacher "
                           "(the scenario's scripted teacher: every scenario of the paper has one)")
    play.add_argument("--episodes", type=int, default=1, metavar="K",
                      help="episodes per instruction / setting / target and seed (default 1)")
    play.add_argument("--seeds", type=_int_list, default=[0], metavar="S,S,...",
                      help="seeds; tables give mean and std over them (default 0)")
    play.add_argument("--max-steps", type=int, default=None, metavar="N",
                      help="cut every episode after N steps (default: play it out)")
    add_acting_options(play)
    play.add_argument("--opponent", choices=("builtin_ai", "policy"), default="builtin_ai",
                      help="5v5 opponent: gfootball's AI (default) or the same policy under random styles")
    play.add_argument("--opponent-difficulty", type=float, default=0.05, metavar="D",
                      help="the built-in AI's difficulty in [0, 1] (default 0.05)")
    play.add_argument("--env-version", type=int, default=None, metavar="V",
                      help="the env version to play (default: the one the policy was trained on; 0 for random)")
    play.add_argument("--workers", type=int, default=1, metavar="W", help="parallel worker processes (default 1)")
    play.add_argument("--no-progress", action="store_true", help="no progress bars")
    words = parser.add_argument_group("instructions and translators")
    words.add_argument("--types", type=name_list, default=None, metavar="T,T,...",
                       help="instruction types: normal, long, short, unseen, inference (default all)")
    words.add_argument("--max-instructions", type=int, default=None, metavar="N",
                       help="at most N instructions per type (per tactic in 5v5), a fixed sample")
    words.add_argument("--instructions", metavar="FILE", default=None, help="an instruction JSONL file to use instead")
    words.add_argument("--held-out", action="store_true",
                       help="only the test part of the paper's split (seed 0), which the shipped TALAR models never saw")
    words.add_argument("--repeats", type=int, default=1, metavar="R",
                       help="translations per instruction (default 1; with DTP add --no-cache for fresh ones)")
    add_dtp_options(words, several_llms=True)
    words.add_argument("--option", action="append", default=[], metavar="TRANSLATOR.KEY=VALUE",
                       help="an option for a translator's from_options, e.g. talar.model_path=FILE (repeatable)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", nargs="?", choices=STUDIES,
                        help="alignment | execution (Table 2, Figures 4, 11; 5v5: Figures 12, 5) | indicators "
                             "(Table 3) | combinations (Table 11) | extremes (Table 12) | sweep (Figure 13) | controllability "
                             "(does each style act?) | replay (Figure 6)")
    parser.add_argument("--translator", type=name_list, default=None, metavar="NAME",
                        help="dtp or talar (alignment, execution, replay of an instruction)")
    add_common_arguments(parser)
    styles = parser.add_argument_group("style studies and replays")
    styles.add_argument("--params", type=name_list, default=None, metavar="P,P,...",
                        help="style parameters for indicators / sweep / controllability (default all that apply); "
                             "extremes: the rows of these parameters, and 'baseline' the baseline style's own")
    styles.add_argument("--step", type=float, default=0.05, help="sweep step (default 0.05: 21 values)")
    styles.add_argument("--instruction", default=None, help="replay: the instruction to translate and play")
    styles.add_argument("--style", default=None, metavar="K=V,...", help="replay: the style to play (others neutral)")
    styles.add_argument("--format", choices=("gif", "mp4"), default="gif", help="replay file format (default gif)")
    styles.add_argument("--frame-every", type=int, default=1, metavar="N", help="replay: one frame every N steps")
    styles.add_argument("--width", type=int, default=640, help="football replay width in pixels (default 640)")


def translator_setup(names: list[str], args: argparse.Namespace) -> tuple[list[str], dict[str, dict]]:
    """Translator labels and their options from the command line (dtp per --llm, --option pairs)."""
    labels: list[str] = []
    options: dict[str, dict] = {}
    dtp_common = {"cache": not args.no_cache, "cache_dir": args.cache_dir, "record": args.record,
                  "on_no_table": args.on_no_table}
    for name in names:
        if name == "dtp" and len(args.llm) > 1:
            for spec in args.llm:
                labels.append(f"dtp:{spec}")
                options[f"dtp:{spec}"] = {**dtp_common, "llm": spec}
        elif name == "dtp" or name.startswith("dtp:"):
            spec = name.split(":", 1)[1] if ":" in name else (args.llm[0] if args.llm else None)
            labels.append(name)
            options[name] = {**dtp_common, "llm": spec}
        else:
            labels.append(name)
            options[name] = {}
    if args.llm and not any(label.startswith("dtp") for label in labels):
        raise ValueError("--llm is for the dtp translator, which is not among the translators")
    for item in args.option:
        key, eq, value = item.partition("=")
        target, dot, key = key.partition(".") if "." in key else ("", "", key)
        if not eq or not key.strip():
            raise ValueError(f"--option {item!r}: write TRANSLATOR.KEY=VALUE")
        if not target:
            if len(labels) != 1:
                raise ValueError(f"--option {item!r}: name the translator, e.g. talar.{key}={value}")
            target = labels[0]
        matching = [label for label in labels if label == target or label.split(":", 1)[0] == target]
        if not matching:
            raise ValueError(f"--option {item!r}: {target!r} is not among the translators {', '.join(labels)}")
        for label in matching:
            options[label][key.strip()] = value
    return labels, options


def parse_style(text: str | None) -> dict[str, float] | None:
    if text is None:
        return None
    style = {}
    for item in text.split(","):
        name, eq, value = item.partition("=")
        if not eq:
            raise ValueError(f"--style {text!r}: write NAME=VALUE pairs separated by commas")
        try:
            style[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--style: {name.strip()!r} = {value!r} is not a number") from None
    return style


def study_config(study: str, translators: list[str], args: argparse.Namespace):
    """The StudyConfig of a command line."""
    from lcmsp.evaluation.episodes import RunConfig
    from lcmsp.evaluation.studies import StudyConfig

    if not args.scenario:
        raise ValueError("--scenario is required (or give --from-results DIR)")
    labels, options = translator_setup(translators, args)
    return StudyConfig(
        study=study, scenario=args.scenario, translators=labels, translator_options=options, types=args.types,
        max_instructions=args.max_instructions, instructions_path=args.instructions, held_out=args.held_out,
        repeats=args.repeats,
        episodes=args.episodes, seeds=args.seeds, params=getattr(args, "params", None),
        step=getattr(args, "step", 0.05),
        run=RunConfig(policy=args.policy, max_steps=args.max_steps, deterministic=args.deterministic,
                      opponent=args.opponent, opponent_difficulty=args.opponent_difficulty,
                      env_version=getattr(args, "env_version", None)),
        workers=args.workers, progress=not args.no_progress, instruction=getattr(args, "instruction", None),
        style=parse_style(getattr(args, "style", None)), replay_format=getattr(args, "format", "gif"),
        replay_every=getattr(args, "frame_every", 1), replay_width=getattr(args, "width", 640),
        command=" ".join(["lcmsp", *map(shlex.quote, sys.argv[1:])]) if sys.argv else "",
    )


def output_folder(args: argparse.Namespace, study: str) -> Path:
    from datetime import datetime

    folder = Path(args.out) if args.out else Path("reports") / f"{study}-{args.scenario}-{datetime.now():%Y%m%d-%H%M%S}"
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--out {folder} is a file, not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not args.overwrite:
        raise ValueError(f"--out {folder} is not empty; give --overwrite or another folder")
    return folder


def finish(files: list[Path], folder: Path) -> int:
    print(f"wrote {len(files)} files to {folder}/ (summary: {folder / 'summary.md'})")
    return 0


def execute(config, folder: Path, command: str) -> int:
    """Run a checked study into ``folder``; an LLM failure that stops it is exit status 1."""
    from lcmsp.evaluation.studies import run_study
    from lcmsp.llm.base import LLMError

    try:
        files = run_study(config, folder)
    except LLMError as error:
        print(f"lcmsp {command}: error: {error}", file=sys.stderr)
        return 1
    return finish(files, folder)


def regenerate(folder: str) -> int:
    from lcmsp.evaluation.report import write_report

    files = write_report(folder)
    return finish(files, Path(folder))


def run(args: argparse.Namespace) -> int:
    if args.from_results:
        return regenerate(args.from_results)
    if not args.study:
        raise ValueError("name a study (alignment, execution, ...) or give --from-results DIR")
    config = study_config(args.study, args.translator or [], args)
    config.check()
    return execute(config, output_folder(args, args.study), "evaluate")
