"""`lcmsp compare --translators dtp,talar`: translators side by side on the same instructions and episodes.

For the low-level scenarios: alignment accuracy and execution success per
instruction type (Table 2, Figures 4 and 11); for 5v5: the style parameters
per tactic (Figure 12) and the tactics' in-game metrics (Figure 5). Every
translator gets the same instructions and the same episode seeds. With
``--episodes 0`` only the translations are compared. ``--from-results DIR``
regenerates a saved comparison's report.
"""

from __future__ import annotations

import argparse

from lcmsp.commands.evaluate import name_list, add_common_arguments, execute, output_folder, regenerate, study_config

HELP = "compare translators (dtp, talar, several LLMs) on alignment and execution; write a report folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--translators", type=name_list, default=None, metavar="T,T,...",
                        help="translators to compare, e.g. dtp,talar (dtp once per --llm when several are given)")
    add_common_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if args.from_results:
        return regenerate(args.from_results)
    if not args.translators:
        raise ValueError("--translators is required, e.g. --translators dtp,talar (or give --from-results DIR)")
    study = "execution" if args.episodes > 0 else "alignment"
    config = study_config(study, args.translators, args)
    config.check()
    return execute(config, output_folder(args, "compare"), "compare")
