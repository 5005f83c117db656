"""`lcmsp instruct`: run a policy and steer it with instructions while it plays (paper Figure 1).

Instructions come from a timed script (``--script FILE``: lines ``STEP<TAB>instruction``
or JSONL, see ``lcmsp.instruct.parse_script``) or, without one, from stdin, one per
line, applied as soon as they are translated. Each instruction ends a *segment*;
its metrics are printed when the next one starts and at the end of an episode.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

HELP = "run a trained policy and change its style with instructions from a script or stdin"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, choices=["highway", "grf-single-player", "grf-two-player", "grf-5v5"])
    parser.add_argument("--checkpoint", required=True, help="policy.pt, checkpoint.pt or run folder of `lcmsp train`; 'random' for a random policy")
    parser.add_argument("--translator", default="talar", choices=["talar", "dtp"])
    parser.add_argument("--llm", default=None, help="LLM spec for DTP (see `lcmsp translate --help`)")
    parser.add_argument("--script", default=None, help="timed instruction script; without it instructions are read from stdin")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=None, help="cut each episode after this many steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target", default="team_0", help="football: the team (or agent) the instructions steer")
    parser.add_argument("--json", action="store_true", help="one JSON object per segment on stdout")


class _Segment:
    """Metrics of the steps since the last style change."""

    def __init__(self, env, scenario: str, target: str) -> None:
        self.env, self.scenario, self.target = env, scenario, target
        self.start()

    def start(self) -> None:
        self.steps, self.reward = 0, 0.0
        self._speed, self._lane_changes, self._crashed = 0.0, 0, False
        if self.scenario != "highway":
            self._before = dataclasses.replace(self.env.team_stats(self._team()))
            self._before.moves = dict(self._before.moves)

    def _team(self) -> str:
        return self.target.split("_player_")[0]

    def record(self, reward: float, info: dict | None) -> None:
        self.steps += 1
        self.reward += reward
        if self.scenario == "highway" and info is not None:
            self._speed += info["speed_mps"]
            self._lane_changes += bool(info["lane_change_action"])
            self._crashed |= bool(info["crashed"])

    def metrics(self) -> dict[str, float]:
        if self.scenario == "highway":
            return {"average_speed_mps": self._speed / max(self.steps, 1),
                    "lane_change_action_ratio": self._lane_changes / max(self.steps, 1), "crashed": float(self._crashed)}
        now, before = self.env.team_stats(self._team()), self._before
        steps = max(now.steps - before.steps, 1)
        return {
            "goals": now.goals_for - before.goals_for, "conceded": now.goals_against - before.goals_against,
            "shots": now.shots - before.shots, "passes": now.passes - before.passes,
            "hold_ball": (now.hold_steps - before.hold_steps) / steps, "mean_x": (now.sum_x - before.sum_x) / steps,
            "mean_y": (now.sum_y - before.sum_y) / steps,
            **{f"{kind}_moves": now.moves[kind] - before.moves[kind] for kind in now.moves},
        }


def run(args: argparse.Namespace) -> int:
    import importlib

    from envs.styles import get_spec
    from lcmsp import instruct as controls
    from lcmsp.translator import make_translator
    from marl.policy import load_policy

    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    spec = get_spec(args.scenario)
    policy = load_policy(args.checkpoint, args.scenario, seed=args.seed)
    options = {"llm": args.llm} if args.translator == "dtp" else {}
    translator = make_translator(args.translator, scenario=args.scenario, **options)
    script = controls.load_script(args.script) if args.script else []

    version = int(getattr(policy, "env_version", 0))  # the env the policy was trained on
    if args.scenario == "highway":
        from envs.versions import make_highway_env

        env = make_highway_env(version)
        apply, target = controls.highway_applier(env), None
    else:
        from envs.versions import football_module_name

        env = importlib.import_module(football_module_name(args.scenario, version)).parallel_env(
            **({"opponent": "builtin_ai"} if args.scenario == "grf-5v5" else {}))
        apply, target = controls.football_applier(env), args.target
    controller = controls.InstructionController(translator, args.scenario, apply, default_target=target, script=script)
    if not script:
        print("type an instruction and press Enter (Ctrl-D to finish)", file=sys.stderr)
        controls.LineReader(sys.stdin, controller, on_error=lambda m: print(m, file=sys.stderr)).start()

    def emit(episode: int, segment: _Segment, instruction: str | None, style) -> None:
        entry = {"episode": episode, "instruction": instruction, "steps": segment.steps, "reward": segment.reward,
                 "style": {k: round(v, 3) for k, v in spec.to_dict(style).items()}, "metrics": segment.metrics()}
        if args.json:
            print(json.dumps(entry), flush=True)
            return
        print(f"\nepisode {episode}, {segment.steps} steps under: {instruction or '(initial style)'}")
        print("  style:   " + ", ".join(f"{k}={v}" for k, v in entry["style"].items()))
        print("  metrics: " + ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                       for k, v in entry["metrics"].items()))

    try:
        for episode in range(args.episodes):
            seed = args.seed + episode
            if args.scenario == "highway":
                obs, _ = env.reset(seed=seed, options={"style": controller.style()})
                observations = {"ego": obs}
            else:
                observations, _ = env.reset(seed=seed, options={"styles": {target: controller.style()}})
            controller.start_episode()
            segment, label, step = _Segment(env, args.scenario, target or ""), None, 0
            current = controller.style()
            while True:
                changes = controller.on_step(step)
                if changes:
                    if segment.steps:
                        emit(episode, segment, label, current)
                    segment.start()
                    label, current = changes[-1].instruction, changes[-1].style
                    if args.scenario == "highway":  # the style is part of the observation
                        observations["ego"][-spec.dim:] = current
                actions = policy.act(observations)
                if args.scenario == "highway":
                    obs, reward, terminated, truncated, info = env.step(actions["ego"])
                    observations, done = {"ego": obs}, terminated or truncated
                    segment.record(float(reward), info)
                else:
                    observations, rewards, _, _, _ = env.step(actions)
                    done = not env.agents
                    segment.record(sum(rewards.values()) / max(len(rewards), 1), None)
                step += 1
                if done or (args.max_steps is not None and step >= args.max_steps):
                    break
            emit(episode, segment, label, current)
    finally:
        controller.close()
        env.close()
    return 0
