"""How closely an imitation copy follows its scripted teacher, and where it does not.

    .venv/bin/python benchmarks/teacher_agreement.py --scenario grf-5v5 --policy checkpoints/grf-5v5-imitate \
        [--seeds 0,1] [--opponent builtin:0.05] [--max-steps N]

Plays one episode per seed with the scenario's teacher acting (``lcmsp imitate``'s round 0, so every policy
meets the same states), and at each agent's state compares the policy's most likely action with the teacher's
(``marl.imitation.teacher_agreement``). Prints, per group, the states, how often the most likely action is the
teacher's and the mean probability the policy gives it; football groups each agent's state by who has the ball
(``carrier``: this agent, ``team``: a teammate, ``none``: nobody of its team) and each action by its name, the
eight directions as ``move``. Ends with ``RESULT teacher_agreement_<scenario> <share>`` (all states, the most
likely action).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from envs.scenarios import get_scenario, scenario_names  # noqa: E402


def football_kind(env, slot: int, action: int) -> tuple[str, str]:
    from envs.football.engine import ACTION_NAMES
    from envs.football.team_view import OWNER_OWN

    inner = getattr(env, "inner", env)
    agent = inner.possible_agents[slot]
    team, index = agent.rsplit("_player_", 1)
    view = inner.team_view(team)
    me = int(view.controlled[int(index)])
    state = ("carrier" if view.owner_player == me else "team") if view.owner == OWNER_OWN else "none"
    return state, "move" if 1 <= action <= 8 else ACTION_NAMES[action]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, choices=scenario_names())
    parser.add_argument("--policy", required=True, help="a run folder, checkpoint.pt or policy.pt")
    parser.add_argument("--seeds", default="0,1", help="one teacher episode per seed (default 0,1)")
    parser.add_argument("--opponent", default="agents",
                        help="5v5: agents (self-play, both teams labelled) or builtin:<difficulty>")
    parser.add_argument("--max-steps", type=int, default=None, help="cut each episode after N steps")
    args = parser.parse_args()
    import torch

    from marl.adapters import make_adapter
    from marl.checkpoint import load_inference_policy
    from marl.imitation import ImitationConfig, load_teacher, teacher_agreement

    torch.set_num_threads(1)
    scenario = get_scenario(args.scenario)
    ImitationConfig(opponent=args.opponent).validate()
    if args.opponent != "agents" and not scenario.self_play:
        parser.error(f"{args.scenario} always plays the built-in AI; leave --opponent out")
    try:
        policy = load_inference_policy(args.policy, args.scenario)
    except ValueError as error:
        parser.error(str(error))
    adapter = make_adapter(args.scenario, policy.env_version)
    seeds = [int(s) for s in args.seeds.split(",")]
    kind = football_kind if args.scenario.startswith("grf") else None
    try:
        groups = teacher_agreement(policy.net, adapter, load_teacher(args.scenario), seeds, args.opponent, kind,
                                   args.max_steps)
    finally:
        adapter.close()
    print(f"{'group':28s} {'states':>7s} {'most likely = teacher':>22s} {'p(teacher action)':>18s}")
    for key in sorted(groups, key=lambda k: (k != "all", k.count("/"), k)):
        g = groups[key]
        print(f"{key:28s} {g['states']:7d} {g['greedy']:22.3f} {g['prob']:18.3f}")
    print(f"RESULT teacher_agreement_{args.scenario} {groups['all']['greedy']:.3f}")


if __name__ == "__main__":
    main()
