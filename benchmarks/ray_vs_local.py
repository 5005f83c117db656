"""Training throughput of the Ray backend (2 actors) against the local backend (2 processes), in one run.

Both train the same scenario with the same config and seed; the first update
(worker start-up) is not timed. Prints agent transitions per second for each
and ends with ``RESULT ray_vs_local <ray / local>``.
"""

from __future__ import annotations

import argparse

from marl.config import TrainConfig
from marl.trainer import Trainer


def throughput(backend: str, args) -> float:
    config = TrainConfig.for_scenario(args.scenario, **{
        "updates": args.updates, "rollout.num_workers": 2, "rollout.backend": backend,
        "rollout.batch_size": args.batch_size, "checkpoint_every": args.updates,
    })
    trainer = Trainer(config, f"{args.run_dir}/{backend}", tensorboard=False)
    try:
        trainer.run(progress=False)
    finally:
        trainer.close()
    timed = trainer.history[1:]
    return sum(h.agent_steps for h in timed) / sum(h.seconds for h in timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="grf-5v5")
    parser.add_argument("--updates", type=int, default=4)
    parser.add_argument("--batch-size", type=int, default=4096)
    parser.add_argument("--run-dir", default="/tmp/lcmsp-bench-ray")
    args = parser.parse_args()
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    rates = {}
    for backend in ("local", "ray", "local"):  # local twice, around ray, to see the machine's drift
        rates.setdefault(backend, []).append(throughput(backend, args))
        print(f"{args.scenario} {backend:5s}: {rates[backend][-1]:8.1f} agent transitions/s")
    ray.shutdown()
    local = sum(rates["local"]) / len(rates["local"])
    print(f"RESULT ray_vs_local {rates['ray'][0] / local:.3f}")


if __name__ == "__main__":
    main()
