"""A/B of the critic: the scalar critic against the per-term one, same scenario, seed and env-step budget.

    .venv/bin/python benchmarks/critic_ab.py --scenario highway --env-version 1 --updates 300 [--seed 0]
    .venv/bin/python benchmarks/critic_ab.py --scalar-run runs/highway-v1-scalar --per-term-run runs/highway-v1-per-term

The first form trains both arms one after the other with ``scripts/train_highway.sh``'s recipe (the
other settings are those of ``--recipe``'s config.json when given); the second scores two finished
runs (for example two trainings run side by side in the background), each at its latest checkpoint,
after checking that they differ only in the critic. Each arm ends with ``lcmsp evaluate
controllability``; the script prints both tables' scores and
``RESULT per_term_critic_gain <per-term minus scalar controllable fraction>``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lcmsp.evaluation import controllability  # noqa: E402
from lcmsp.evaluation.report import load_results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARMS = ("scalar", "per_term")


def train(arm: str, run_dir: Path, args: argparse.Namespace) -> None:
    command = [str(ROOT / ".venv/bin/lcmsp"), "train", "--scenario", args.scenario, "--env_version",
               str(args.env_version), "--run-dir", str(run_dir), "--seed", str(args.seed), "--updates",
               str(args.updates), "--no-progress", "--critic.per_term", "true" if arm == "per_term" else "false"]
    if (run_dir / "checkpoint.pt").exists():
        command.append("--resume")
    else:
        for name, value in args.recipe.items():
            command += [f"--{name}", str(value)]
    subprocess.run(command, check=True)


def score(run_dir: Path, args: argparse.Namespace) -> tuple[float, str]:
    out = run_dir / "controllability"
    command = [sys.executable, str(ROOT / "benchmarks/controllability.py"), "--scenario", args.scenario, "--policy",
               str(run_dir), "--episodes", str(args.episodes), "--seeds", args.seeds, "--workers", str(args.workers),
               "--out", str(out)]
    if not (out / "raw").exists():
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    results = controllability.analyse(load_results(out).episodes)
    k, n = controllability.score(results)
    responding = ", ".join(r.parameter for r in results if r.responds) or "none"
    return k / n, f"{controllability.summary_line(results)} ({responding})"


def _settings(run_dir: Path) -> dict:
    config = json.loads((run_dir / "config.json").read_text())
    config.pop("updates")
    config["critic"].pop("per_term")
    return config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="scalar vs per-term critic at the same budget")
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--env-version", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--out", default="runs/critic-ab", help="folder of the two arms' runs")
    parser.add_argument("--scalar-run", default=None, help="score this finished scalar-critic run instead")
    parser.add_argument("--per-term-run", default=None, help="... and this per-term one")
    parser.add_argument("--episodes", type=int, default=4, help="controllability episodes per setting and seed")
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    args.recipe = {
        "checkpoint_every": 10, "rollout.num_workers": 2, "rollout.envs_per_worker": 2, "rollout.batch_size": 4096,
        "ppo.learning_rate": 3e-4, "ppo.adam_beta1": 0.9, "ppo.epochs": 4, "ppo.gamma": 0.99,
        "ppo.entropy_coef": 0.03, "ppo.entropy_coef_final": 0.01, "ppo.entropy_anneal_updates": 300,
        "styles.eval_share": 0.5,
    }
    if (args.scalar_run is None) != (args.per_term_run is None):
        parser.error("give both --scalar-run and --per-term-run, or neither")
    if args.scalar_run:
        runs = {"scalar": Path(args.scalar_run), "per_term": Path(args.per_term_run)}
        if _settings(runs["scalar"]) != _settings(runs["per_term"]):
            raise SystemExit("the two runs differ in more than the critic (compare their config.json)")
    else:
        runs = {arm: Path(args.out) / arm for arm in ARMS}
        for arm in ARMS:
            train(arm, runs[arm], args)
    fractions = {}
    for arm in ARMS:
        progress = [json.loads(line) for line in (runs[arm] / "progress.jsonl").read_text().splitlines()]
        fractions[arm], line = score(runs[arm], args)
        print(f"{arm:<9} {runs[arm]}: update {progress[-1]['update']}, {progress[-1]['env_steps']} env steps; {line}")
    print(f"RESULT per_term_critic_gain {fractions['per_term'] - fractions['scalar']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
