"""`lcmsp demo`: the main job. Instructions are translated, the shipped policy plays under each, and every
episode is judged by the instruction's success criteria.

Offline the translator is TALAR; with an LLM configured (``--llm`` or ``$LCMSP_LLM``, e.g. an
OpenAI-compatible URL ``openai:MODEL@http://127.0.0.1:8000/v1``) it is DTP.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

HELP = "translate a few instructions, play the shipped policy under each and judge the results"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("instructions", nargs="*", metavar="INSTRUCTION",
                        help="instructions, or dataset ids such as normal-034 (default: a few from the dataset)")
    from lcmsp.demo import DEFAULT_SCENARIO, demo_scenarios
    from lcmsp.translator import translator_names

    parser.add_argument("--scenario", default=DEFAULT_SCENARIO, choices=demo_scenarios())
    parser.add_argument("--checkpoint", default=None,
                        help="policy.pt or run folder (default: the shipped checkpoints/SCENARIO/policy.pt); "
                        "'random' for a random policy")
    parser.add_argument("--translator", default=None, choices=translator_names(),
                        help="default: dtp when an LLM is configured, talar otherwise")
    parser.add_argument("--llm", default=None, metavar="SPEC",
                        help="LLM for DTP (default: $LCMSP_LLM; see docs/dtp.md)")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per instruction (default 2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-steps", type=int, default=None, help="cut each episode after this many steps")
    parser.add_argument("--out", default="runs/demo", help="folder for replays and demo.json (default runs/demo)")
    parser.add_argument("--no-replay", action="store_true", help="write no replays")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON only")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from envs.styles import get_spec
    from lcmsp import demo
    from lcmsp.translator import make_translator

    llm = args.llm or os.environ.get("LCMSP_LLM")
    name = args.translator or ("dtp" if llm else "talar")
    options = {"llm": llm} if name == "dtp" else {}
    translator = make_translator(name, scenario=args.scenario, **options)
    spec = get_spec(args.scenario)
    checkpoint = args.checkpoint if args.checkpoint is not None else demo.default_checkpoint(args.scenario)
    if not args.json:
        print(f"LCMSP demo: {args.scenario}, policy {checkpoint}, translator {name}"
              + (" (LLM)" if name == "dtp" else " (offline)"))

    def on_episode(item, record) -> None:
        if record.job.episode == 0:  # the instruction's first episode: show what it was translated to
            cells = demo.degree_cells(spec, item.translation)
            print(f"\n\"{item.text}\"")
            print("  style: " + ", ".join(f"{k}={v}" for k, v in cells.items())
                  + ("" if item.labelled else "  (free text: judged against its translation)"))
        verdicts = demo.judge(args.scenario, item.target, record.stats)
        success = demo.succeeded(args.scenario, item.target, record.stats)
        metrics = demo.shown_metrics(args.scenario, item, record)
        print(f"  episode {record.job.episode + 1}: {record.steps} steps"
              + (f", plays {record.side}" if record.side else "") + "; "
              + ", ".join(f"{k}={v:.2f}" for k, v in metrics.items()))
        print("    criteria: " + ", ".join(f"{k} {'met' if v else 'not met'}" for k, v in verdicts.items())
              + f" -> {'SUCCESS' if success else 'failure'}")

    items = demo.run_demo(args.scenario, translator, args.instructions, checkpoint=checkpoint,
                          episodes=args.episodes, seed=args.seed, max_steps=args.max_steps,
                          out_dir=None if args.no_replay else args.out,
                          on_episode=None if args.json else on_episode)
    result = demo.summary(args.scenario, items)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "demo.json").write_text(json.dumps(result, indent=2))
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        print()
        return 0
    print("\nStyle table (Float degrees as 0-1, option groups by the option chosen, - for no preference)")
    print(demo.style_table(spec, items))
    print("\nSummary")
    for number, item in enumerate(items, start=1):
        successes = item.successes(args.scenario)
        match = item.translation_matches_label()
        note = "" if match is None else ("; translation = label" if match else "; translation differs from the label")
        print(f"  [{number}] {sum(successes)}/{len(successes)} episodes met {', '.join(item.target)}{note}"
              + (f"; replay {item.replay}" if item.replay else ""))
    print(f"\nsummary written to {out / 'demo.json'}")
    return 0

