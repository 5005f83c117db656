"""Steps per second of lcmsp/HighwayStyle-v0 against stock highway-env at the same setting.

All envs run the paper's setting (highway-v0, 4 lanes, 50 vehicles, 10 Hz
simulation and policy, 40 s episodes) with the same seeds and the same action
sequence; since the accelerated simulation reproduces stock trajectories, every
env plays exactly the same episodes (resets included), so the timings compare
equal work. Rounds alternate between the envs so that load from other
processes on the machine hits them alike.

    .venv/bin/python benchmarks/highway_speed.py [--steps 600] [--rounds 3]

Prints the figures and ends with ``RESULT highway_speedup <ratio>``: steps per
second of ``HighwayStyleEnv`` (accelerated) over stock ``highway-v0``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402
import highway_env  # noqa: E402,F401  (registers highway-v0)

from envs.highway import HighwayStyleConfig, HighwayStyleEnv  # noqa: E402
from envs.highway.fast_sim import AcceleratedHighwayEnv  # noqa: E402


@dataclass
class Args:
    """Benchmark size; the defaults finish in about a minute on one core."""

    steps: int = 600
    """Env steps per env per round."""
    rounds: int = 3
    """Alternating rounds over all envs."""
    seed: int = 0
    """Seed of the first episode (each reset after it adds one) and of the actions."""
    lane_change_share: float = 0.1
    """Share of random lane-change / speed commands among the actions; the rest is IDLE."""


def _parse() -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in fields(Args):
        parser.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    return Args(**vars(parser.parse_args()))


def _actions(args: Args) -> list[int]:
    rng = np.random.default_rng(args.seed)
    commands = rng.integers(0, 5, size=args.steps)
    return np.where(rng.random(args.steps) < args.lane_change_share, commands, 1).tolist()


def _run(env: gym.Env, actions: list[int], seed: int) -> float:
    """Seconds to play ``actions``, resetting with consecutive seeds at each episode's end."""
    start = time.perf_counter()
    env.reset(seed=seed)
    episode = 0
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            episode += 1
            env.reset(seed=seed + episode)
    return time.perf_counter() - start


def main() -> None:
    args = _parse()
    config = HighwayStyleConfig()
    makers: dict[str, Callable[[], gym.Env]] = {
        "stock highway-v0": lambda: gym.make("highway-v0", config=config.highway_config()).unwrapped,
        "accelerated highway-v0 (AcceleratedHighwayEnv)": lambda: AcceleratedHighwayEnv(config=config.highway_config()),
        "HighwayStyleEnv, stock simulation": lambda: HighwayStyleEnv(config, accelerated=False),
        "HighwayStyleEnv (lcmsp/HighwayStyle-v0)": lambda: HighwayStyleEnv(config),
    }
    envs = {name: make() for name, make in makers.items()}
    actions = _actions(args)
    seconds = {name: 0.0 for name in envs}
    for _ in range(args.rounds):
        for name, env in envs.items():
            seconds[name] += _run(env, actions, args.seed)
    total_steps = args.steps * args.rounds
    print(f"setting: {config.highway_config()}")
    print(f"{total_steps} steps per env ({args.rounds} rounds of {args.steps}), same seeds and actions for all")
    for name, elapsed in seconds.items():
        print(f"{name:48s} {total_steps / elapsed:8.1f} steps/s  ({elapsed:6.2f} s)")
    stock = seconds["stock highway-v0"]
    print(f"accelerated simulation alone: {stock / seconds['accelerated highway-v0 (AcceleratedHighwayEnv)']:.2f}x stock")
    print(f"RESULT highway_speedup {stock / seconds['HighwayStyleEnv (lcmsp/HighwayStyle-v0)']:.2f}")


if __name__ == "__main__":
    main()
