"""`lcmsp policy`: what a policy file holds (scenario, env version, how it acts), and set how it acts.

``lcmsp policy checkpoints/grf-5v5`` prints what the file says about itself;
``--acting greedy`` rewrites it so that every command that plays it (`lcmsp evaluate`,
`lcmsp match`, `lcmsp serve`, the benchmarks) takes its most likely actions unless told
``--sample``; ``--temperature 0.5`` makes its sampling draw the likely actions more often
(the logits divided by 0.5). The weights are unchanged and the file is replaced atomically.
"""

from __future__ import annotations

import argparse

HELP = "show what a policy file holds, or set how it acts by default (--acting greedy|sample, --temperature T)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", help="a policy.pt or checkpoint.pt, or the run folder holding one")
    parser.add_argument("--acting", choices=("sample", "greedy"), default=None,
                        help="rewrite the file to act so by default: sample (what PPO trains) or greedy (the most "
                             "likely action; copies of a scripted teacher play well only so)")
    parser.add_argument("--temperature", type=float, default=None,
                        help="rewrite the file to sample at this temperature, a positive number: the logits are "
                             "divided by it (1: as trained; below 1 nearer greedy)")
    parser.add_argument("--json", action="store_true", help="print as JSON")


def describe(data: dict) -> dict:
    """The facts about a loaded policy file that a user picks it by."""
    meta = data["meta"]
    facts = {"scenario": meta["scenario"], "env_version": int(meta.get("env_version", 0)),
             "spec_version": meta["spec_version"], "acting": meta.get("acting", "sample"),
             "temperature": float(meta.get("temperature", 1.0)),
             "critic": "per term: " + ", ".join(meta["value_terms"]) if meta.get("value_terms") else "scalar"}
    if "update" in data:  # written by lcmsp train
        facts["update"] = int(data["update"])
        facts["env_steps"] = int(data.get("env_steps", 0))
    if data.get("imitation"):
        rounds = data["imitation"]
        facts["imitation"] = f"{len(rounds)} DAgger rounds, {rounds[-1]['states']} states"
    return facts


def run(args: argparse.Namespace) -> int:
    import json

    from marl.checkpoint import load_file, set_acting

    if args.acting is not None or args.temperature is not None:
        written = set_acting(args.path, args.acting, args.temperature)
        facts = describe(load_file(written))
        print(f"{written} now acts {facts['acting']} by default, sampling at temperature {facts['temperature']:g}",
              flush=True)
    facts = describe(load_file(args.path))
    if args.json:
        print(json.dumps(facts, indent=2))
    else:
        for key, value in facts.items():
            print(f"{key + ':':<14}{value}")
    return 0
