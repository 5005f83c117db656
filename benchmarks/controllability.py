"""Controllability score of a policy: the share of a scenario's style parameters that act.

    .venv/bin/python benchmarks/controllability.py --scenario highway --policy checkpoints/highway \
        [--episodes 4] [--seeds 0,1] [--workers 2] [--max-steps N] [--deterministic | --sample] [--out DIR]
    .venv/bin/python benchmarks/controllability.py --from-results DIR     # score a finished study again

Runs ``lcmsp evaluate controllability`` (lcmsp/evaluation/controllability.py: every parameter at each
setting, the others random; a parameter responds when its indicator moves in the paper's direction by
the gap its criterion needs, with a bootstrap interval above 0), prints one line per parameter, then
``controllable styles: k / n`` and ``RESULT controllable_<scenario> <k / n>``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from envs.scenarios import scenario_names  # noqa: E402
from lcmsp.commands import add_acting_options  # noqa: E402
from lcmsp.evaluation import controllability  # noqa: E402
from lcmsp.evaluation.report import load_results  # noqa: E402


def run_study(args: argparse.Namespace) -> Path:
    from lcmsp.evaluation.episodes import RunConfig
    from lcmsp.evaluation.studies import StudyConfig, run_study as run

    out = Path(args.out or f"reports/controllability-{args.scenario}")
    config = StudyConfig(
        study="controllability", scenario=args.scenario, episodes=args.episodes, seeds=args.seeds,
        run=RunConfig(policy=args.policy, max_steps=args.max_steps, opponent_difficulty=0.05,
                      deterministic=args.deterministic),
        workers=args.workers, progress=False,
        command=f"benchmarks/controllability.py --scenario {args.scenario} --policy {args.policy}"
                + {True: " --deterministic", False: " --sample", None: ""}[args.deterministic],
    )
    run(config, out)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="controllability score of a multi-style policy")
    parser.add_argument("--scenario", choices=scenario_names())
    parser.add_argument("--policy", default="random", help="a checkpoint folder or file, or random")
    parser.add_argument("--episodes", type=int, default=4, help="episodes per setting and seed")
    parser.add_argument("--seeds", type=lambda t: [int(s) for s in t.split(",") if s], default=[0, 1])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=None, help="cut episodes after N steps (5v5 matches)")
    add_acting_options(parser)
    parser.add_argument("--out", default=None, help="report folder (default reports/controllability-SCENARIO)")
    parser.add_argument("--from-results", default=None, metavar="DIR", help="score the raw results of DIR instead")
    args = parser.parse_args(argv)
    if args.from_results is None and not args.scenario:
        parser.error("give --scenario (and --policy), or --from-results DIR")

    folder = Path(args.from_results) if args.from_results else run_study(args)
    results = controllability.analyse(load_results(folder).episodes)
    if not results:
        raise SystemExit(f"{folder} holds no controllability episodes")
    scenario = results[0].scenario
    print(f"{'parameter':<20}{'indicator':<22}{'rho':>7}{'95% CI':>18}{'difference':>12}{'needed':>9}  responds")
    for r in results:
        print(f"{r.parameter:<20}{r.indicator:<22}{r.rho:>7.2f}{f'[{r.rho_low:.2f}, {r.rho_high:.2f}]':>18}"
              f"{r.difference:>12.3g}{r.needed:>9.3g}  {'yes' if r.responds else 'no'}")
    k, n = controllability.score(results)
    print(controllability.summary_line(results))
    print(f"RESULT controllable_{scenario} {k / n:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
