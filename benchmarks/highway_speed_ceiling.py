"""How often can Speed 1 be met in the highway scenario's traffic, under each Table 11 target that asks for it?

Speed 1's criterion asks for an average of at least 27.5 m/s over the 40 s drive without a crash
(docs/highway.md, "Success criteria"), while the scenario's 50 other vehicles drive at 20-24 m/s.
A car that keeps its lane follows them; only overtaking lifts the average. This measures what the
project's scripted style driver (``envs.highway.driver.StyleDriver``, which reads the simulation
the policy does not see) reaches at each Table 11 target that contains Speed 1, and what pressing
FASTER on every step without ever changing lanes reaches: the ceiling of a Change Lane 0 target,
which allows one change a minute at most. Both drive ``lcmsp/HighwayStyle-v3``, behind its safety
shield, so FASTER into a slower car is braked instead of crashing. Each target is judged with the
evaluation's own criteria (``envs.highway.metrics.evaluate_success``); parameters a target leaves
out are neutral, as in ``lcmsp evaluate combinations``.

    .venv/bin/python benchmarks/highway_speed_ceiling.py [--episodes 12] [--seed 0]

Prints, per player and target, the average speed, the share of drives meeting Speed 1 and the
share meeting the whole target, then ends with ``RESULT highway_speed1_one_lane_met <share>``:
the share of FASTER-only drives that meet Speed 1.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from envs.highway.driver import StyleDriver  # noqa: E402
from envs.highway.metrics import EpisodeMetrics, evaluate_success  # noqa: E402
from envs.highway.style_env_v3 import HighwayStyleEnvV3  # noqa: E402
from envs.styles import HIGHWAY  # noqa: E402

FASTER = 3
# The Table 11 targets (sets 1 and 2) that ask for Speed 1.
TARGETS: tuple[dict[str, float], ...] = (
    {"speed": 1.0},
    {"speed": 1.0, "change_lane": 0.0},
    {"speed": 1.0, "change_lane": 1.0},
    {"speed": 1.0, "lane_left": 1.0},
    {"speed": 1.0, "lane_middle": 1.0},
    {"speed": 1.0, "lane_right": 1.0},
)


@dataclass
class Args:
    """Benchmark size; the defaults took about 5 minutes on one shared core."""

    episodes: int = 12
    """Drives per player and target."""
    seed: int = 0
    """Seed of the first drive; drive i uses seed + i, the same drives for every player and target."""


def _parse() -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in fields(Args):
        parser.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    return Args(**vars(parser.parse_args()))


def _drive(env, target: dict[str, float], seed: int, player: str) -> EpisodeMetrics:
    """One drive at ``target`` (the other parameters neutral) by ``player``; its episode metrics."""
    env.reset(seed=seed, options={"style": HIGHWAY.to_vector(target, fill_neutral=True)})
    driver = StyleDriver() if player == "driver" else None
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(driver.act(env) if driver is not None else FASTER)
        done = terminated or truncated
    return env.episode_metrics()


def _label(target: dict[str, float]) -> str:
    return ", ".join(f"{name}={value:g}" for name, value in target.items())


def main() -> None:
    args = _parse()
    env = HighwayStyleEnvV3()
    plan = [("driver", target) for target in TARGETS] + [("faster, one lane", {"speed": 1.0, "change_lane": 0.0})]
    print(f"{args.episodes} drives each on lcmsp/HighwayStyle-v3 (seeds {args.seed}-{args.seed + args.episodes - 1})")
    print("| player | target | speed (m/s) | lane changes / min | crashed | Speed 1 met | target met |")
    print("|---|---|---|---|---|---|---|")
    one_lane_met = float("nan")
    for player, target in plan:
        runs = [_drive(env, target, args.seed + i, player) for i in range(args.episodes)]
        speeds = np.array([m.average_speed_mps for m in runs])
        changes = np.array([m.lane_changes_per_min for m in runs])
        crashed = np.mean([m.crashed for m in runs])
        speed_met = np.mean([evaluate_success(m, {"speed": 1.0})["speed"] for m in runs])
        target_met = np.mean([all(evaluate_success(m, target).values()) for m in runs])
        print(f"| {player} | {_label(target)} | {speeds.mean():.1f} ± {speeds.std():.1f} | {np.nanmean(changes):.1f} "
              f"| {crashed:.0%} | {speed_met:.0%} | {target_met:.0%} |", flush=True)
        if player == "faster, one lane":
            one_lane_met = float(speed_met)
    env.close()
    print(f"RESULT highway_speed1_one_lane_met {one_lane_met:.3f}")


if __name__ == "__main__":
    main()
