"""`lcmsp train`: train a multi-style policy on a scenario.

Every field of :class:`marl.config.TrainConfig` is an option, typed as the
field: ``--updates 50 --ppo.learning_rate 1e-4 --rollout.num_workers 2``.
"""

from __future__ import annotations

import argparse

from envs.scenarios import scenario_names
from marl.config import TrainConfig, field_types, set_field

HELP = "train a style-conditioned policy (dual-clip PPO) and write checkpoints, logs and TensorBoard files"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("--run-dir", default=None, help="output folder (default runs/<scenario>-seed<seed>)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--backend", dest="cfg:rollout.backend", choices=["local", "ray"], default=None,
                        help="where rollout workers run (same as --rollout.backend)")
    parser.add_argument("--address", dest="cfg:rollout.ray_address", default=None, metavar="ADDR",
                        help="Ray cluster address for --backend ray (same as --rollout.ray_address)")


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """``--scenario`` and one option per :class:`TrainConfig` field (``dest`` ``cfg:<field>``)."""
    parser.add_argument("--scenario", required=True, choices=scenario_names())
    defaults = TrainConfig()
    for name, kind in field_types(defaults).items():
        if name == "scenario":
            continue
        section, _, field_name = name.rpartition(".")
        owner = getattr(defaults, section) if section else defaults
        doc = _field_doc(type(owner), field_name)
        # Values stay text here and are converted by set_field, which knows each field's type.
        parser.add_argument(f"--{name}", dest=f"cfg:{name}", default=None, metavar=kind.__name__.upper(), help=doc)


def _field_doc(cls, name: str) -> str:
    import ast
    import inspect

    try:
        tree = ast.parse(inspect.getsource(cls))
    except (OSError, TypeError):
        return ""
    body = tree.body[0].body
    for node, following in zip(body, body[1:]):
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", None) == name:
            if isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant):
                return str(following.value.value)
    return ""


def _stop_cleanly_on_signals() -> None:
    """SIGINT and SIGTERM both save a checkpoint and stop.

    A shell starts background jobs with SIGINT ignored, so ``kill -INT`` on a
    run started with ``&`` or nohup would do nothing; and SIGTERM (``kill``,
    a scheduler's time-out) would otherwise stop the run without saving.
    """
    import signal

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, interrupt)


def run(args: argparse.Namespace) -> int:
    from marl.trainer import Trainer

    overrides = {key[4:]: value for key, value in vars(args).items() if key.startswith("cfg:") and value is not None}
    config = TrainConfig.for_scenario(args.scenario, **overrides)
    run_dir = args.run_dir or f"runs/{args.scenario}-seed{config.seed}"
    if args.resume:  # the options given apply over the checkpoint's settings; the trainer refuses real changes
        from marl.trainer import stored_config

        config = stored_config(run_dir)
        config.scenario = args.scenario
        for name, value in overrides.items():
            set_field(config, name, value)
    trainer = Trainer(config, run_dir, resume=args.resume)
    _stop_cleanly_on_signals()
    try:
        history = trainer.run(progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"\ninterrupted: checkpoint of update {trainer.update} saved in {run_dir}; continue with --resume")
        return 130
    finally:
        trainer.close()
    last = history[-1] if history else None
    print(f"trained {trainer.update} updates, {trainer.env_steps} env steps; checkpoint and policy in {run_dir}")
    if last is not None and last.mean_return is not None:
        print(f"last update: mean episode return {last.mean_return:.3f} over {last.episodes} episodes")
    return 0
