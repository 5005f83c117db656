"""Where a highway policy crashes at Speed 1: the last steps before each crash, and what kind of crash it was.

Plays a trained policy (or the scripted driver) on drives asking for Speed 1, the six Table 11 targets
that contain it in turn (``benchmarks/highway_speed_ceiling.py``'s, the other parameters neutral), and
sorts each crash by the state of the road in its last ``--window`` steps, from the simulation:

* ``slower car ahead, a lane open``: the ego rear-ended a car driving slower than the ego's slowest
  target speed (20 m/s, so braking could not keep it clear) while a neighbouring lane cleared the safety
  shield's lane-change margins on at least one of those steps;
* ``slower car ahead, no lane open``: the same with both neighbouring lanes closed throughout;
* ``other``: anything else (a car ahead that braking could have kept clear of, a car cutting in, a car
  from behind).

The first kind is what ``lcmsp/HighwayStyle-v5``'s steering shield removes (docs/highway.md, "v5").

    .venv/bin/python benchmarks/highway_crashes.py [--policy checkpoints/highway] [--env-version V]
        [--episodes 48] [--seed 1000] [--window 10] [--steer-gap M --steer-ttc S]

``--steer-gap`` / ``--steer-ttc`` set v5's steering margins (``ShieldSettings.steer_gap_m`` / ``steer_ttc_s``).

Prints each crash (drive, target, step, the ego's speed and the car it hit) and the counts per kind, then
ends with ``RESULT highway_speed1_crash_share <share>``: the share of the drives that crashed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.highway_speed_ceiling import TARGETS  # noqa: E402
from envs.highway.shield import ShieldSettings, brake_needed, neighbour_lanes  # noqa: E402
from envs.scenarios import get_scenario  # noqa: E402
from envs.styles import HIGHWAY  # noqa: E402

KINDS = ("slower car ahead, a lane open", "slower car ahead, no lane open", "other")


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="checkpoints/highway", help="a policy file or run folder, or 'teacher'")
    parser.add_argument("--env-version", type=int, default=None, help="default: the policy's own (the driver: v2)")
    parser.add_argument("--episodes", type=int, default=48, help="drives; drive i asks for TARGETS[i %% 6]")
    parser.add_argument("--seed", type=int, default=1000, help="drive i uses seed + i")
    parser.add_argument("--window", type=int, default=10, help="steps before a crash that its kind looks at")
    parser.add_argument("--steer-gap", type=float, default=None, help="v5: steer once the slower car is this near (m)")
    parser.add_argument("--steer-ttc", type=float, default=None, help="v5: ...or this many seconds from it")
    args = parser.parse_args()
    if args.episodes < 1 or args.window < 1:
        parser.error("--episodes and --window must be at least 1")
    for name in ("steer_gap", "steer_ttc"):
        if getattr(args, name) is not None and getattr(args, name) <= 0:
            parser.error(f"--{name.replace('_', '-')} must be positive")
    return args


def _kind(window: list[dict]) -> str:
    last = window[-1]
    if not last["own"].front_speed < last["slowest"] or last["own"].front_gap > 2.0:
        return KINDS[2]
    margins = ShieldSettings()
    open_lane = any(lane.clears(step["speed"], margins.front_margin_m, margins.rear_margin_m)
                    for step in window for lane in (step["left"], step["right"]))
    return KINDS[0] if open_lane else KINDS[1]


def main() -> None:
    args = _parse()
    from marl.policy import load_policy

    scenario = get_scenario("highway")
    policy = load_policy(args.policy, "highway")
    version = args.env_version if args.env_version is not None else getattr(policy, "env_version", 2)
    steering = {}
    if args.steer_gap is not None or args.steer_ttc is not None:
        if version < 5:
            raise SystemExit(f"--steer-gap / --steer-ttc set v5's steering shield; v{version} does not steer")
        default = ShieldSettings()
        gap = default.steer_gap_m if args.steer_gap is None else args.steer_gap
        ttc = default.steer_ttc_s if args.steer_ttc is None else args.steer_ttc
        steering = {"shield": ShieldSettings(steer=True, steer_gap_m=gap, steer_ttc_s=ttc)}
    env = scenario.make_env(scenario.check_version(version), **steering)
    inner = env.inner
    shield = inner.config.shield if hasattr(inner.config, "shield") else None
    print(f"{args.policy} on lcmsp/HighwayStyle-v{version}, {args.episodes} drives at Speed 1 "
          f"(seeds {args.seed}-{args.seed + args.episodes - 1})"
          + (f"; steering within {shield.steer_gap_m:g} m or {shield.steer_ttc_s:g} s" if shield and shield.steer else ""))
    counts = dict.fromkeys(KINDS, 0)
    crashes = 0
    for i in range(args.episodes):
        target = TARGETS[i % len(TARGETS)]
        observations, _ = env.reset(seed=args.seed + i, options={"style": HIGHWAY.to_vector(target, fill_neutral=True)})
        if hasattr(policy, "on_reset"):
            policy.on_reset(env)
        window: list[dict] = []
        done, info, steps = False, {}, 0
        while not done:
            sim = inner.sim
            ego = sim.vehicle
            lanes = neighbour_lanes(sim.road, ego, inner.config.lanes_count)
            window = (window + [{"speed": float(ego.velocity[0]), "slowest": float(min(ego.target_speeds)),
                                 "left": lanes[0], "own": lanes[1], "right": lanes[2]}])[-args.window:]
            observations, _, terminated, truncated, infos = env.step(policy.act(observations))
            info = infos["ego"]
            done = terminated["ego"] or truncated["ego"]
            steps += 1
        if info.get("crashed"):
            crashes += 1
            kind = _kind(window)
            counts[kind] += 1
            own = window[-1]["own"]
            print(f"drive {i} ({', '.join(f'{k}={v:g}' for k, v in target.items())}): crashed at step "
                  f"{steps}, {window[-1]['speed']:.1f} m/s, the car ahead {own.front_gap:.1f} m away at "
                  f"{own.front_speed:.1f} m/s, braking needed: {brake_needed(own, window[-1]['speed'], ShieldSettings())}"
                  f" - {kind}", flush=True)
    env.close()
    print("| kind | crashes |")
    print("|---|---|")
    for kind in KINDS:
        print(f"| {kind} | {counts[kind]} |")
    print(f"crashed in {crashes} of {args.episodes} drives")
    print(f"RESULT highway_speed1_crash_share {crashes / args.episodes:.3f}")


if __name__ == "__main__":
    main()
