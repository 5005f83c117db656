"""`lcmsp translate`: turn one instruction into style parameters and show how.

Prints the degree table, the style parameters and the translator's reasoning,
or with ``--json`` one JSON object for programs. DTP options (``--llm``,
cache, recording) go to :class:`lcmsp.dtp.translator.DTPTranslator`; other
translators are built through :func:`lcmsp.translator.make_translator` with
``scenario`` and any ``--option KEY=VALUE`` pairs.
"""

from __future__ import annotations

import argparse
import json
import sys

from lcmsp.commands import add_dtp_options, add_scenario_option

HELP = "translate an instruction into style parameters (DTP with an LLM, or TALAR)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("instruction", help="the instruction, in quotes")
    add_scenario_option(parser, required=True)
    parser.add_argument("--translator", default="dtp", help="dtp (default) or talar")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_dtp_options(parser, several_llms=False)
    parser.add_argument(
        "--option", action="append", default=[], metavar="KEY=VALUE",
        help="extra option for a non-dtp translator's from_options (repeatable)",
    )


def _translator_options(args: argparse.Namespace) -> dict:
    if args.translator == "dtp":
        if args.option:
            raise ValueError("--option is for other translators; dtp takes --llm, --cache-dir, --record, --on-no-table")
        return {
            "llm": args.llm,
            "cache_dir": args.cache_dir,
            "cache": not args.no_cache,
            "record": args.record,
            "on_no_table": args.on_no_table,
        }
    options = {}
    for item in args.option:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise ValueError(f"--option {item!r}: write KEY=VALUE")
        options[name.strip()] = value
    return options


def run(args: argparse.Namespace) -> int:
    from envs.styles import get_spec
    from lcmsp.llm.base import LLMError
    from lcmsp.translator import make_translator

    spec = get_spec(args.scenario)
    options = _translator_options(args)
    try:
        translator = make_translator(args.translator, scenario=args.scenario, **options)
    except ModuleNotFoundError as error:
        print(f"lcmsp translate: error: translator {args.translator!r} is not available ({error})", file=sys.stderr)
        return 2
    except LLMError as error:  # e.g. a model folder that does not load
        print(f"lcmsp translate: error: {error}", file=sys.stderr)
        return 1
    try:
        translation = translator.translate(args.scenario, args.instruction)
    except LLMError as error:
        print(f"lcmsp translate: error: {error}", file=sys.stderr)
        return 1
    from_cache = bool(getattr(translator, "last_from_cache", False))
    if args.json:
        payload = translation.to_json()
        # float32 -> float gives 0.30000001192092896; six decimals read back as the same float32
        payload["style"] = {name: round(value, 6) for name, value in payload["style"].items()}
        payload["from_cache"] = from_cache
        client = getattr(translator, "client", None)
        if client is not None:
            payload["model"] = client.model
        print(json.dumps(payload, indent=2, ensure_ascii=False))
        return 0
    print(_report(spec, translation, from_cache))
    return 0


def _report(spec, translation, from_cache: bool) -> str:
    """The human-readable form: degree table, style parameters, reasoning, warnings."""
    from lcmsp.dtp.prompts import style_labels
    from lcmsp.translator import FLOAT_DEGREES, NO_PREFERENCE

    labels = style_labels(spec)
    source = " (from cache)" if from_cache else ""
    lines = [f"{translation.translator} translation for {spec.scenario}{source}: {translation.instruction}", "", "Degree table"]
    width = max(len(key) for key in labels)
    for param in spec.float_params:
        degree = translation.degrees.get(param.name, FLOAT_DEGREES // 2)
        lines.append(f"  {labels[param.name]:<9} {param.name:<{width}}  {degree:>2}/{FLOAT_DEGREES}")
    for group in spec.groups:
        option = translation.degrees.get(group.name, NO_PREFERENCE)
        meaning = "no preference" if option == NO_PREFERENCE else group.option_labels[option]
        lines.append(f"  {labels[group.name]:<9} {group.name:<{width}}  {option:>2}    {meaning}")
    lines += ["", "Style parameters"]
    name_width = max(len(name) for name in spec.names)
    lines += [f"  {name:<{name_width}}  {value:.2f}" for name, value in translation.style_dict().items()]
    lines += ["", "Reasoning"]
    lines += [f"  {line}" for line in (translation.reasoning or "(none given)").splitlines()]
    if translation.warnings:
        lines += ["", "Warnings"] + [f"  - {warning}" for warning in translation.warnings]
    return "\n".join(lines)
