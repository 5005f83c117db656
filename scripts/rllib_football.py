"""Train one PPO policy shared by every agent of a football scenario with RLlib (new API stack, CPU).

    .venv/bin/python scripts/rllib_football.py                                   # single-player, 5 iterations
    .venv/bin/python scripts/rllib_football.py --scenario grf_5v5_v0 --iterations 20 --train-batch-size 4000

The env is registered with ``register_env`` as ``ParallelPettingZooEnv`` over
``envs.registry.flat_parallel_env``: each agent observes one float32 ``Box``,
``[observation | style | action_mask]``. :class:`MaskedPPOTorchRLModule` is
RLlib's default PPO module with the mask (the last 19 values) applied to the
logits, so illegal actions are never sampled; the env keeps
``invalid_action="raise"`` by default, so a masking bug fails loudly. One JSON
line is printed per iteration.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ray  # noqa: E402
import torch  # noqa: E402
from ray.rllib.algorithms import Algorithm  # noqa: E402
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule  # noqa: E402
from ray.rllib.core.columns import Columns  # noqa: E402
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec  # noqa: E402
from ray.rllib.core.rl_module.rl_module import RLModuleSpec  # noqa: E402
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv  # noqa: E402
from ray.rllib.utils.torch_utils import FLOAT_MIN  # noqa: E402
from ray.tune.registry import register_env  # noqa: E402

from envs.registry import FOOTBALL_ENVS, flat_parallel_env  # noqa: E402

POLICY = "shared"


@dataclass
class RLlibFootballArgs:
    """The example's settings; the defaults train a few iterations in about a minute on 2 cores."""

    scenario: str = "grf_single_player_v0"
    """A name of envs.registry.FOOTBALL_ENVS."""
    iterations: int = 5
    """Calls of algo.train()."""
    train_batch_size: int = 1000
    """Env steps sampled per iteration (RLlib's train_batch_size_per_learner; each gives one step per agent)."""
    minibatch_size: int = 250
    """Steps per SGD minibatch."""
    num_epochs: int = 2
    """Passes over each batch."""
    lr: float = 3e-4
    """Adam learning rate."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the policy and value MLPs."""
    num_env_runners: int = 0
    """Remote sampling workers (0: sample in the driver)."""
    num_cpus: int = 2
    """CPUs given to ray.init."""
    invalid_action: str = "raise"
    """What the env does with an illegal action ("raise" or "idle")."""
    seed: int = 0
    """Seed of RLlib and the envs."""


class MaskedPPOTorchRLModule(DefaultPPOTorchRLModule):
    """RLlib's default PPO module over a flat observation whose last ``action_space.n`` values are the action mask."""

    def _forward(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        return self._masked(super()._forward(batch, **kwargs), batch)

    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        return self._masked(super()._forward_train(batch, **kwargs), batch)

    def _masked(self, output: dict[str, Any], batch: dict[str, Any]) -> dict[str, Any]:
        mask = batch[Columns.OBS][..., -self.action_space.n:]
        # log(0) = -inf, clamped to the most negative float so that softmax gives exactly 0 without NaNs.
        output[Columns.ACTION_DIST_INPUTS] = output[Columns.ACTION_DIST_INPUTS] + torch.clamp(torch.log(mask), min=FLOAT_MIN)
        return output


def make_rllib_env(scenario: str, env_config: dict[str, Any]) -> ParallelPettingZooEnv:
    """The env creator given to ``register_env``; ``env_config`` goes to the football env."""
    return ParallelPettingZooEnv(flat_parallel_env(scenario, **dict(env_config)))


def build_config(args: RLlibFootballArgs) -> PPOConfig:
    """Register the scenario (as ``lcmsp_<scenario>``) and return the PPO config that trains it."""
    if args.scenario not in FOOTBALL_ENVS:
        raise ValueError(f"unknown scenario {args.scenario!r}; known: {', '.join(FOOTBALL_ENVS)}")
    env_name = f"lcmsp_{args.scenario}"
    register_env(env_name, functools.partial(make_rllib_env, args.scenario))
    module_spec = RLModuleSpec(module_class=MaskedPPOTorchRLModule,
                               model_config={"fcnet_hiddens": list(args.hidden), "vf_share_layers": False})
    return (
        PPOConfig()
        # RLlib's env pre-check steps with unmasked random actions, which "raise" rejects.
        .environment(env_name, env_config={"invalid_action": args.invalid_action}, disable_env_checking=True)
        .framework("torch")
        .env_runners(num_env_runners=args.num_env_runners, num_envs_per_env_runner=1)
        .learners(num_learners=0)
        .multi_agent(policies={POLICY}, policy_mapping_fn=lambda agent_id, episode, **kwargs: POLICY)
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={POLICY: module_spec}))
        .training(train_batch_size_per_learner=args.train_batch_size, minibatch_size=args.minibatch_size,
                  num_epochs=args.num_epochs, lr=args.lr)
        .debugging(seed=args.seed)
    )


def train(algo: Algorithm, iterations: int) -> list[dict[str, Any]]:
    """Run ``iterations`` calls of ``algo.train()``, printing and returning one summary per iteration."""
    summaries = []
    for iteration in range(1, iterations + 1):
        result = algo.train()
        learner = result["learners"][POLICY]
        runners = result["env_runners"]
        summaries.append({
            "iteration": iteration,
            "env_steps_sampled": int(runners["num_env_steps_sampled_lifetime"]),
            "policy_steps_sampled": int(runners["num_module_steps_sampled_lifetime"][POLICY]),
            "policy_steps_trained": int(learner["num_module_steps_trained_lifetime"]),
            "episodes": int(runners.get("num_episodes_lifetime", 0)),
            # NaN until an episode has ended (single-player episodes last up to 400 steps).
            "episode_return_mean": _finite_or_none(runners.get("episode_return_mean")),
            "policy_loss": float(learner["policy_loss"]),
            "vf_loss": float(learner["vf_loss"]),
            "entropy": float(learner["entropy"]),
        })
        print(json.dumps(summaries[-1]), flush=True)
    return summaries


def _finite_or_none(value: Any) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


def main(argv: list[str] | None = None) -> int:
    defaults = RLlibFootballArgs()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=defaults.scenario, choices=FOOTBALL_ENVS)
    parser.add_argument("--iterations", type=int, default=defaults.iterations)
    parser.add_argument("--train-batch-size", type=int, default=defaults.train_batch_size)
    parser.add_argument("--minibatch-size", type=int, default=defaults.minibatch_size)
    parser.add_argument("--num-epochs", type=int, default=defaults.num_epochs)
    parser.add_argument("--lr", type=float, default=defaults.lr)
    parser.add_argument("--invalid-action", default=defaults.invalid_action, choices=("raise", "idle"))
    parser.add_argument("--num-env-runners", type=int, default=defaults.num_env_runners)
    parser.add_argument("--num-cpus", type=int, default=defaults.num_cpus)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    args = RLlibFootballArgs(**{**asdict(defaults), **vars(parser.parse_args(argv))})

    ray.init(num_cpus=args.num_cpus, include_dashboard=False)
    try:
        algo = build_config(args).build_algo()
        try:
            train(algo, args.iterations)
        finally:
            algo.stop()
    finally:
        ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
