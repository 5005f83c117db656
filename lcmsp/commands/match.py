"""`lcmsp match`: a short 5v5 match between two teams under different random styles."""

from __future__ import annotations

import argparse

HELP = "play a 5v5 match between two teams with random styles and print each team's in-game metrics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=600, help="steps to play (the full match is 3000; 10 steps = 1 s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the styles, sides and engine")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    import json

    import numpy as np
    from tqdm import tqdm

    from envs.football import grf_5v5_v0

    if not 1 <= args.steps <= 3000:
        raise ValueError(f"--steps must be between 1 and 3000, got {args.steps}")
    env = grf_5v5_v0.parallel_env()
    rng = np.random.default_rng(args.seed)
    # No trained policy ships yet: players pick uniformly among their legal actions.
    observations, infos = env.reset(seed=args.seed)
    sides = {team: infos[f"{team}_player_0"]["side"] for team in env.teams}
    styles = {team: env.spec.to_dict(env.style(f"{team}_player_0")) for team in env.teams}
    returns = dict.fromkeys(env.teams, 0.0)
    for _ in tqdm(range(args.steps), desc="5v5 match", unit="step", disable=args.json):
        actions = {agent: int(rng.choice(np.flatnonzero(obs["action_mask"]))) for agent, obs in observations.items()}
        observations, rewards, *_ = env.step(actions)
        for agent, reward in rewards.items():
            returns[agent.rsplit("_player_", 1)[0]] += reward / env.scenario.outfield_per_team
        if not env.agents:
            break
    metrics = {team: env.team_stats(team).metrics() for team in env.teams}
    env.close()
    result = {team: {"side": sides[team], "style": styles[team], "return": returns[team], "metrics": metrics[team]}
              for team in metrics}
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    for team, entry in result.items():
        print(f"\n{team} (plays {entry['side']}, mean return per player {entry['return']:+.3f})")
        print("  style: " + ", ".join(f"{name}={value:.2f}" for name, value in entry["style"].items()))
    names = list(metrics["team_0"])
    print(f"\n{'metric':<20}" + "".join(f"{team:>12}" for team in metrics))
    for name in names:
        print(f"{name:<20}" + "".join(f"{metrics[team][name]:>12.3f}" for team in metrics))
    return 0
