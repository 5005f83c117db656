"""`lcmsp` command line.

Each subcommand lives in its own module, which defines ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. Modules import their heavy
dependencies inside ``run`` so that ``lcmsp --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# subcommand -> module
_COMMANDS: dict[str, str] = {
    "demo": "lcmsp.commands.demo",
    "compare": "lcmsp.commands.compare",
    "evaluate": "lcmsp.commands.evaluate",
    "match": "lcmsp.commands.match",
    "translate": "lcmsp.commands.translate",
    "train": "lcmsp.commands.train",
    "imitate": "lcmsp.commands.imitate",
    "policy": "lcmsp.commands.policy",
    "instruct": "lcmsp.commands.instruct",
    "serve": "lcmsp.commands.serve",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lcmsp", description="Language-conditioned multi-style policies.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in _COMMANDS.items():
        module = importlib.import_module(module_name)
        command = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except ValueError as error:  # bad input: one clear sentence, no traceback
        print(f"lcmsp {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
