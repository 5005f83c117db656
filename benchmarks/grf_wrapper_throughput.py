"""Throughput of our football envs against gfootball's own ``FootballEnv`` on the same scenario.

Both envs live in one process and are stepped in alternating rounds, so that
machine noise hits both alike; only the ``step`` calls are timed (random
actions are drawn outside the timer, legal ones for our env). The raw env is
gfootball's stock ``FootballEnv`` controlling the same players of the same
level, returning its raw per-player observations; ours adds features, action
masks, styles, events, rewards and metrics for every agent.

    python benchmarks/grf_wrapper_throughput.py --scenario all

prints steps/s for both and ends with ``RESULT <scenario>_wrapper_ratio <ours / raw>``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from envs.football import grf_5v5_v0, grf_single_player_v0, grf_two_player_v0
from envs.football.engine import N_ACTIONS
from envs.football.scenarios import episode_plan

MODULES = {"grf_5v5": grf_5v5_v0, "grf_single_player": grf_single_player_v0, "grf_two_player": grf_two_player_v0}


def _raw_env(module):
    from gfootball.env import config as gf_config
    from gfootball.env import football_env

    scenario = module.SCENARIO
    episode_plan(scenario)  # registers the level
    n = scenario.outfield_per_team
    players = f"agent:left_players={n},right_players={n}" if scenario.both_teams_can_be_agents else f"agent:left_players={n}"
    return football_env.FootballEnv(gf_config.Config({
        "level": scenario.level, "action_set": "default", "players": [players], "real_time": False,
    })), (2 * n if scenario.both_teams_can_be_agents else n)


def _time_ours(env, state, steps: int, rng: np.random.Generator) -> float:
    elapsed = 0.0
    for _ in range(steps):
        if not env.agents:
            state["obs"], _ = env.reset(seed=int(rng.integers(1 << 30)))
        actions = {agent: int(rng.choice(np.flatnonzero(state["obs"][agent]["action_mask"]))) for agent in env.agents}
        start = time.perf_counter()
        state["obs"], *_ = env.step(actions)
        elapsed += time.perf_counter() - start
    return elapsed


def _time_raw(env, n_players: int, state, steps: int, rng: np.random.Generator) -> float:
    elapsed = 0.0
    for _ in range(steps):
        if state["done"]:
            env.reset()
        actions = rng.integers(N_ACTIONS, size=n_players).tolist()
        start = time.perf_counter()
        _, _, state["done"], _ = env.step(actions)
        elapsed += time.perf_counter() - start
    return elapsed


def measure(name: str, rounds: int, steps: int, seed: int = 0) -> float:
    module = MODULES[name]
    ours = module.parallel_env()
    raw, n_players = _raw_env(module)
    rng = np.random.default_rng(seed)
    ours_state = {"obs": ours.reset(seed=seed)[0]}
    raw.reset()
    raw_state = {"done": False}
    _time_ours(ours, ours_state, 50, rng)  # warm up both
    _time_raw(raw, n_players, raw_state, 50, rng)
    ours_time = raw_time = 0.0
    for _ in range(rounds):
        ours_time += _time_ours(ours, ours_state, steps, rng)
        raw_time += _time_raw(raw, n_players, raw_state, steps, rng)
    total = rounds * steps
    ours_rate, raw_rate = total / ours_time, total / raw_time
    print(f"{name}: {len(ours.possible_agents)} agents, {total} steps each")
    print(f"  ours (features, masks, rewards): {ours_rate:8.1f} steps/s  ({1e3 / ours_rate:.2f} ms/step)")
    print(f"  gfootball FootballEnv (raw obs): {raw_rate:8.1f} steps/s  ({1e3 / raw_rate:.2f} ms/step)")
    ours.close()
    raw.close()
    return ours_rate / raw_rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=[*MODULES, "all"], default="all")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=400, help="steps per round and env")
    args = parser.parse_args()
    names = list(MODULES) if args.scenario == "all" else [args.scenario]
    ratios = {name: measure(name, args.rounds, args.steps) for name in names}
    for name, ratio in ratios.items():
        print(f"RESULT {name}_wrapper_ratio {ratio:.3f}")


if __name__ == "__main__":
    main()
