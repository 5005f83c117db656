"""`lcmsp match`: a short 5v5 match between two teams under different random styles.

Both teams are played by one policy (the shipped 5v5 starter policy when there is one),
each under its own style.
"""

from __future__ import annotations

import argparse

HELP = "play a 5v5 match between two teams with random styles and print each team's in-game metrics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=600, help="steps to play (the full match is 3000; 10 steps = 1 s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the styles, sides and engine")
    parser.add_argument("--checkpoint", default=None,
                        help="the policy playing both teams (default: the shipped checkpoints/grf-5v5/policy.pt "
                        "if present, else random); 'random' picks uniformly among legal actions")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    import json

    from tqdm import tqdm

    from envs.football import grf_5v5_v0
    from lcmsp.demo import default_checkpoint
    from marl.policy import load_policy

    if not 1 <= args.steps <= 3000:
        raise ValueError(f"--steps must be between 1 and 3000, got {args.steps}")
    source = args.checkpoint
    if source is None:
        source = str(default_checkpoint("grf-5v5")) if default_checkpoint("grf-5v5").is_file() else "random"
    policy = load_policy(source, "grf-5v5", seed=args.seed)
    env = grf_5v5_v0.parallel_env()
    observations, infos = env.reset(seed=args.seed)
    sides = {team: infos[f"{team}_player_0"]["side"] for team in env.teams}
    styles = {team: env.spec.to_dict(env.style(f"{team}_player_0")) for team in env.teams}
    returns = dict.fromkeys(env.teams, 0.0)
    for _ in tqdm(range(args.steps), desc="5v5 match", unit="step", disable=args.json):
        actions = policy.act(observations)
        observations, rewards, *_ = env.step(actions)
        for agent, reward in rewards.items():
            returns[agent.rsplit("_player_", 1)[0]] += reward / env.scenario.outfield_per_team
        if not env.agents:
            break
    metrics = {team: env.team_stats(team).metrics() for team in env.teams}
    env.close()
    result = {"policy": source}
    result.update({team: {"side": sides[team], "style": styles[team], "return": returns[team], "metrics": metrics[team]}
              for team in metrics})
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"policy: {source}")
    for team in metrics:
        entry = result[team]
        print(f"\n{team} (plays {entry['side']}, mean return per player {entry['return']:+.3f})")
        print("  style: " + ", ".join(f"{name}={value:.2f}" for name, value in entry["style"].items()))
    names = list(metrics["team_0"])
    print(f"\n{'metric':<20}" + "".join(f"{team:>12}" for team in metrics))
    for name in names:
        print(f"{name:<20}" + "".join(f"{metrics[team][name]:>12.3f}" for team in metrics))
    return 0
