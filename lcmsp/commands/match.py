"""`lcmsp match`: a short 5v5 match between two teams under different random styles.

Both teams are played by one policy (the shipped 5v5 policy when there is one), each under its own
style, acting as the policy file says unless ``--deterministic`` or ``--sample`` is given.
"""

from __future__ import annotations

import argparse

from lcmsp.commands import add_acting_options

HELP = "play a 5v5 match between two teams with random styles and print each team's in-game metrics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=600, help="steps to play (the full match is 3000; 10 steps = 1 s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the styles, sides and engine")
    parser.add_argument("--checkpoint", default=None,
                        help="the policy playing both teams (default: the shipped checkpoints/grf-5v5/policy.pt "
                        "if present, else random); 'random' picks uniformly among legal actions")
    add_acting_options(parser)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    import json

    from tqdm import tqdm

    from envs.scenarios import get_scenario
    from marl.play import Hook, play
    from marl.policy import acting_of, load_policy
    from marl.shipped import find_shipped_policy

    scenario = get_scenario("grf-5v5")
    if not 1 <= args.steps <= scenario.max_steps:
        raise ValueError(f"--steps must be between 1 and {scenario.max_steps}, got {args.steps}")
    source = args.checkpoint
    if source is None:
        shipped = find_shipped_policy(scenario.name)
        source = str(shipped) if shipped is not None else "random"
    policy = load_policy(source, scenario.name, seed=args.seed)
    env = scenario.make_env(int(getattr(policy, "env_version", 0)), **scenario.env_kwargs(opponent="policy"))
    start: dict = {}

    class Progress(Hook):
        def __init__(self) -> None:
            self.bar = tqdm(total=args.steps, desc="5v5 match", unit="step", disable=args.json)

        def on_reset(self, env, observations, infos) -> None:
            start["sides"] = {team: infos[f"{team}_player_0"]["side"] for team in env.teams}
            start["styles"] = {team: scenario.spec.to_dict(env.style(f"{team}_player_0")) for team in env.teams}

        def after_step(self, env, transition) -> None:
            self.bar.update(1)

        def on_end(self, env, result) -> None:
            self.bar.close()

    try:
        played = play(env, policy, [Progress()], seed=args.seed, max_steps=args.steps,
                      deterministic=args.deterministic)
        players = env.scenario.outfield_per_team
        returns = dict.fromkeys(env.teams, 0.0)
        for agent, value in played.returns.items():
            returns[agent.rsplit("_player_", 1)[0]] += value / players
        metrics = {team: scenario.metrics(scenario.stats(env, team)) for team in env.teams}
    finally:
        env.close()
    result = {"policy": source, "acting": acting_of(source, args.deterministic)}
    result.update({team: {"side": start["sides"][team], "style": start["styles"][team], "return": returns[team],
                          "metrics": metrics[team]} for team in metrics})
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"policy: {source} (actions: {result['acting']})")
    for team in metrics:
        entry = result[team]
        print(f"\n{team} (plays {entry['side']}, mean return per player {entry['return']:+.3f})")
        print("  style: " + ", ".join(f"{name}={value:.2f}" for name, value in entry["style"].items()))
    names = list(metrics["team_0"])
    print(f"\n{'metric':<20}" + "".join(f"{team:>12}" for team in metrics))
    for name in names:
        print(f"{name:<20}" + "".join(f"{metrics[team][name]:>12.3f}" for team in metrics))
    return 0
