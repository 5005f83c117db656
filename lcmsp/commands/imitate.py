"""`lcmsp imitate`: copy the scenario's scripted teacher into a policy network (DAgger), for `lcmsp train --init_from`.

The network, critic and style-sampling options are `lcmsp train`'s (``--env_version 2
--network.value_norm true --critic.per_term true``); give the same ones to the
`lcmsp train --init_from` run that continues from it. ``--rounds``, ``--episodes``,
``--beta``, ``--epochs``, ``--batch-size``, ``--learning-rate`` and
``--value-coef`` set the DAgger schedule (:class:`marl.imitation.ImitationConfig`); in 5v5 ``--opponent``
picks self-play (``agents``, both teams labelled) or the built-in AI (``builtin:0.05``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

HELP = "imitate the scenario's scripted teacher (DAgger) and write a policy.pt that lcmsp train --init_from starts from"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from lcmsp.commands import train
    from marl.imitation import ImitationConfig

    train.add_config_arguments(parser)
    parser.add_argument("--run-dir", required=True, help="output folder (policy.pt, imitation.jsonl, config.json)")
    defaults = ImitationConfig()
    for field in dataclasses.fields(ImitationConfig):
        flag = "--" + field.name.replace("_", "-")
        parser.add_argument(flag, dest=f"imitation:{field.name}", type=type(getattr(defaults, field.name)),
                            default=None, metavar=type(getattr(defaults, field.name)).__name__.upper(),
                            help=train._field_doc(ImitationConfig, field.name))


def run(args: argparse.Namespace) -> int:
    from marl.config import TrainConfig
    from marl.imitation import Imitation, ImitationConfig

    overrides = {key[4:]: value for key, value in vars(args).items() if key.startswith("cfg:") and value is not None}
    config = TrainConfig.for_scenario(args.scenario, **overrides)
    imitation = ImitationConfig(**{key[10:]: value for key, value in vars(args).items()
                                   if key.startswith("imitation:") and value is not None})
    job = Imitation(config, args.run_dir, imitation)

    def report(line: dict) -> None:
        crashed = "" if line["crashed"] is None else f", crashed {line['crashed']:.0%}"
        if line.get("goals") is not None:
            crashed += f", goals per episode {line['goals']:.2f}"
        print(f"round {line['round']}: teacher share {line['teacher_share']:.3f}, policy agrees "
              f"{line['policy_agrees']:.1%}{crashed}, mean return {line['mean_return']:.1f}; trained on "
              f"{line['states']} states, accuracy {line['train_accuracy']:.1%} ({line['seconds']:.0f} s)",
              file=sys.stderr, flush=True)

    try:
        job.run(progress=report)
    finally:
        job.close()
    print(f"policy in {args.run_dir}; continue with lcmsp train --scenario {args.scenario} --init_from {args.run_dir}")
    return 0
