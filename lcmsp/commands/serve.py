"""`lcmsp serve`: the live coach console, a local web page where a policy plays and is steered by instructions.

The match runs at watchable speed in a thread of this process (:mod:`lcmsp.console.live`)
and is streamed to every open tab over a WebSocket as positions; the page draws them,
and its instruction boxes, sliders and toggles change the running episode's style
(:mod:`lcmsp.console.app` says why it is FastAPI on uvicorn).
"""

from __future__ import annotations

import argparse
import sys

HELP = "serve the live coach console: watch a policy play in the browser and steer it with instructions"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from envs.scenarios import scenario_names
    from lcmsp.translator import translator_names

    parser.add_argument("--scenario", default="grf-single-player", choices=scenario_names())
    parser.add_argument("--policy", default=None,
                        help="checkpoint path or 'random' (default: the scenario's shipped checkpoints/<scenario>/policy.pt)")
    parser.add_argument("--opponent", default=None, choices=("builtin_ai", "policy"),
                        help="5v5 only: who plays the other team (default builtin_ai; 'policy' controls both teams)")
    parser.add_argument("--translator", default="talar", choices=translator_names())
    parser.add_argument("--llm", default=None, help="LLM spec for DTP (see `lcmsp translate --help`)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default: localhost only)")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--speed", default="1", help="starting speed, a multiple of real time or 'max'")


def run(args: argparse.Namespace) -> int:
    from envs.scenarios import get_scenario
    from lcmsp.console.app import is_loopback, serve
    from lcmsp.console.live import LiveConfig, LiveMatch
    from lcmsp.console.messages import MessageError, parse_speed
    from lcmsp.translator import make_translator
    from marl.policy import load_policy
    from marl.shipped import shipped_policy

    scenario = get_scenario(args.scenario)
    if args.opponent is not None and not scenario.opponents:
        raise ValueError(f"{scenario.name} has no choice of opponent; --opponent is for grf-5v5")
    if not 1 <= args.port <= 65535:
        raise ValueError(f"--port must be between 1 and 65535, got {args.port}")
    try:
        speed = parse_speed(args.speed if args.speed == "max" else float(args.speed))
    except (MessageError, ValueError) as error:
        raise ValueError(f"--speed: {error}") from None
    if args.translator == "dtp" and not args.llm:
        raise ValueError("the DTP translator needs an LLM: give --llm SPEC (see `lcmsp translate --help`)")
    if not is_loopback(args.host):
        print(f"warning: --host {args.host} makes the console reachable from other machines; anyone who can "
              "reach it can watch and steer the match (there is no login)", file=sys.stderr)
    source = args.policy or str(shipped_policy(scenario.name))
    print(f"loading the policy ({source}) and the {args.translator} translator...", file=sys.stderr)
    policy = load_policy(source, scenario.name, seed=args.seed)
    options = {"llm": args.llm} if args.translator == "dtp" else {}
    translator = make_translator(args.translator, scenario=scenario.name, **options)
    match = LiveMatch(scenario, policy, translator, LiveConfig(seed=args.seed, speed=speed, opponent=args.opponent))
    server = serve(match, host=args.host, port=args.port)
    shown = f"[{args.host}]" if ":" in args.host else args.host
    print(f"coach console on http://{shown}:{args.port}/ (Ctrl-C to stop)", file=sys.stderr)
    server.run()
    return 0
