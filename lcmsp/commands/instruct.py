"""`lcmsp instruct`: run a policy and steer it with instructions while it plays (paper Figure 1).

Instructions come from a timed script (``--script FILE``: lines ``STEP<TAB>instruction``
or JSONL, see ``lcmsp.instruct.parse_script``) or, without one, from stdin, one per
line, applied as soon as they are translated. Each instruction ends a *segment*;
its metrics (the scenario's, read from the env's stats) are printed when the next
one starts and at the end of an episode. The episode is played by :func:`marl.play.play`
with an :class:`~lcmsp.instruct.InstructionHook` and a :class:`~lcmsp.instruct.SegmentMeter`.
"""

from __future__ import annotations

import argparse
import json
import sys

HELP = "run a trained policy and change its style with instructions from a script or stdin"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from envs.scenarios import scenario_names
    from lcmsp.translator import translator_names

    parser.add_argument("--scenario", required=True, choices=scenario_names())
    parser.add_argument("--checkpoint", required=True, help="policy.pt, checkpoint.pt or run folder of `lcmsp train`; 'random' for a random policy")
    parser.add_argument("--translator", default="talar", choices=translator_names())
    parser.add_argument("--llm", default=None, help="LLM spec for DTP (see `lcmsp translate --help`)")
    parser.add_argument("--script", default=None, help="timed instruction script; without it instructions are read from stdin")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=None, help="cut each episode after this many steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target", default=None,
                        help="the team (or agent) the instructions steer (default: the learner's team, team_0 in football)")
    parser.add_argument("--json", action="store_true", help="one JSON object per segment on stdout")


def run(args: argparse.Namespace) -> int:
    from envs.scenarios import get_scenario
    from lcmsp import instruct as controls
    from lcmsp.translator import make_translator
    from marl.play import play
    from marl.policy import load_policy

    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    scenario = get_scenario(args.scenario)
    spec = scenario.spec
    policy = load_policy(args.checkpoint, scenario.name, seed=args.seed)
    options = {"llm": args.llm} if args.translator == "dtp" else {}
    translator = make_translator(args.translator, scenario=scenario.name, **options)
    script = controls.load_script(args.script) if args.script else []

    version = int(getattr(policy, "env_version", 0))  # the env the policy was trained on
    env = scenario.make_env(version, **scenario.env_kwargs(opponent="builtin_ai"))
    target = args.target or scenario.learner_team
    controller = controls.InstructionController(translator, scenario.name, controls.env_applier(env),
                                                default_target=target, script=script)
    if not script:
        print("type an instruction and press Enter (Ctrl-D to finish)", file=sys.stderr)
        controls.LineReader(sys.stdin, controller, on_error=lambda m: print(m, file=sys.stderr)).start()

    def emit(episode: int, meter: controls.SegmentMeter, instruction: str | None, style) -> None:
        entry = {"episode": episode, "instruction": instruction, "steps": meter.steps, "reward": meter.reward,
                 "style": {k: round(v, 3) for k, v in spec.to_dict(style).items()}, "metrics": meter.metrics()}
        if args.json:
            print(json.dumps(entry), flush=True)
            return
        print(f"\nepisode {episode}, {meter.steps} steps under: {instruction or '(initial style)'}")
        print("  style:   " + ", ".join(f"{k}={v}" for k, v in entry["style"].items()))
        print("  metrics: " + ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                       for k, v in entry["metrics"].items()))

    try:
        for episode in range(args.episodes):
            meter = controls.SegmentMeter(scenario.name, target.split("_player_")[0])
            segment = {"label": None, "style": controller.style()}

            def on_change(step: int, changes, episode=episode, meter=meter, segment=segment) -> None:
                if meter.steps:
                    emit(episode, meter, segment["label"], segment["style"])
                meter.start(env)
                segment["label"], segment["style"] = changes[-1].instruction, changes[-1].style

            play(env, policy, [controls.InstructionHook(controller, on_change), meter], seed=args.seed + episode,
                 options={"styles": {target: controller.style()}}, max_steps=args.max_steps)
            emit(episode, meter, segment["label"], segment["style"])
    finally:
        controller.close()
        env.close()
    return 0
