"""The `lcmsp` subcommands, one module each, and the options several of them share."""

from __future__ import annotations

import argparse


def add_dtp_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup, *, several_llms: bool) -> None:
    """DTP's options: the LLM (repeatable with ``several_llms``, to compare LLMs), its reply cache and transcript,
    and what an answer without a degree table means."""
    llm_help = "the LLM for dtp, e.g. openai:gpt-4o, vllm:MODEL, openai:MODEL@http://127.0.0.1:8000/v1, " \
               "anthropic:MODEL, transformers:FOLDER, replay:FILE.jsonl (default: $LCMSP_LLM; see docs/dtp.md)"
    if several_llms:
        parser.add_argument("--llm", action="append", default=[], metavar="SPEC",
                            help=llm_help + "; repeat it to compare LLMs, labelled dtp:SPEC")
    else:
        parser.add_argument("--llm", metavar="SPEC", default=None, help=llm_help)
    parser.add_argument("--no-cache", action="store_true", help="dtp: always ask the LLM; do not read or write the cache")
    parser.add_argument("--cache-dir", default=None,
                        help="dtp: reply cache folder (default: $LCMSP_CACHE_DIR or ~/.cache/lcmsp/llm)")
    parser.add_argument("--record", metavar="FILE", default=None, help="dtp: append every LLM exchange to this transcript")
    parser.add_argument("--on-no-table", choices=("error", "neutral"), default="error",
                        help="dtp: when the LLM gives no degree table even when asked again, the translation fails "
                        "(default) or is the neutral style")


def add_scenario_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup, **kwargs) -> None:
    """``--scenario``, a registered scenario's name (``envs.scenarios``); the command checks it, so an unknown
    name gets the registry's sentence and exit code 2."""
    from envs.scenarios import scenario_names

    parser.add_argument("--scenario", metavar="SCENARIO", help=f"one of {', '.join(scenario_names())}", **kwargs)


def add_acting_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--deterministic`` / ``--sample`` into ``args.deterministic`` (True / False); neither leaves None, and a
    trained policy acts as its file says (``acting``: copies of a scripted teacher act greedily)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--deterministic", dest="deterministic", action="store_const", const=True, default=None,
                       help="take the policy's most likely actions (default: as the policy file says; "
                            "lcmsp policy PATH shows it)")
    group.add_argument("--sample", dest="deterministic", action="store_const", const=False,
                       help="sample the policy's actions, whatever its file says")
