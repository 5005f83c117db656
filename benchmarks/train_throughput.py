"""Training throughput against the raw engine's random-action throughput, both with 2 processes.

In one run, per scenario:

1. *raw engine*: 2 processes, each stepping the stock simulator with random
   actions (gfootball's ``FootballEnv`` with all 8 players of the 5v5 level
   controlled; stock ``highway-v0`` at the paper's setting); agent transitions
   per second, summed over the processes.
2. *training*: ``lcmsp train``'s trainer with 2 worker processes (5v5 in
   self-play); agent transitions learned per second of wall time, collection
   *and* updates included. The peak of the summed resident memory of the
   learner and its workers is sampled every 0.2 s.

The VM's speed drifts by 10-40% from one minute to the next, so the two are
interleaved: ``--rounds`` training slices of ``--updates / --rounds`` timed
updates each (plus one, untimed, that starts fresh episodes), each between two
raw-engine slices; each training slice is divided by the mean of its two
neighbours, and the ratio printed is the mean over the slices (each slice's
own ratio is printed too, to show the spread).

The single-player scenario is measured the same way (the raw engine with its
one left player controlled; training with ``scripts/train_football.sh``'s v1
recipe: per-term critic, 4 epochs, 4,096-transition batches, 8 envs per worker,
collection overlapped with the updates and 1 learner thread), with the share of
the training's wall time spent in the PPO update and the share the learner
waited for the workers printed beside it (``--no-overlap``: the workers wait
for each update and the learner has 2 threads, the recipe before 2026-12-21).

Prints them and ends with ``RESULT train_vs_raw_engine <ratio>`` (5v5),
``RESULT train_vs_raw_engine_highway <ratio>`` and
``RESULT train_vs_raw_engine_single_player <ratio>``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import tempfile
import threading
import time

import numpy as np
import psutil


def _raw_football(seconds: float, queue) -> None:
    from gfootball.env import config as gf_config
    from gfootball.env import football_env

    from envs.football.scenarios import FIVE_V_FIVE, episode_plan

    episode_plan(FIVE_V_FIVE)
    env = football_env.FootballEnv(gf_config.Config({
        "level": FIVE_V_FIVE.level, "action_set": "default", "players": ["agent:left_players=4,right_players=4"],
        "real_time": False}))
    env.reset()
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, done, _ = env.step(rng.integers(19, size=8).tolist())
        steps += 1
        if done:
            env.reset()
    queue.put(8 * steps / (time.perf_counter() - start))


def _raw_single_player(seconds: float, queue) -> None:
    from gfootball.env import config as gf_config
    from gfootball.env import football_env

    from envs.football.scenarios import SINGLE_PLAYER_V1, episode_plan, random_layout

    plan = episode_plan(SINGLE_PLAYER_V1)
    env = football_env.FootballEnv(gf_config.Config({
        "level": SINGLE_PLAYER_V1.level, "action_set": "default", "players": ["agent:left_players=1"],
        "real_time": False}))
    rng = np.random.default_rng(0)
    plan.layout = random_layout(SINGLE_PLAYER_V1, rng)
    env.reset()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, done, _ = env.step([int(rng.integers(19))])
        steps += 1
        if done:
            plan.layout = random_layout(SINGLE_PLAYER_V1, rng)  # a fresh start each episode, as the env draws
            env.reset()
    queue.put(steps / (time.perf_counter() - start))


def _raw_highway(seconds: float, queue) -> None:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers highway-v0)

    from envs.highway import HighwayStyleConfig

    env = gym.make("highway-v0", config=HighwayStyleConfig().highway_config())
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(5)))
        steps += 1
        if terminated or truncated:
            env.reset()
    queue.put(steps / (time.perf_counter() - start))


def raw_throughput(target, seconds: float, processes: int = 2) -> float:
    context = mp.get_context("spawn")
    queue = context.Queue()
    workers = [context.Process(target=target, args=(seconds, queue)) for _ in range(processes)]
    for worker in workers:
        worker.start()
    rates = [queue.get() for _ in workers]
    for worker in workers:
        worker.join()
    return float(sum(rates))


class PeakMemory:
    """Samples the summed resident memory of this process and its children."""

    def __init__(self, interval: float = 0.2) -> None:
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(interval,), daemon=True)

    def _run(self, interval: float) -> None:
        me = psutil.Process()
        while not self._stop.is_set():
            total = 0
            for process in [me, *me.children(recursive=True)]:
                try:
                    total += process.memory_info().rss
                except psutil.Error:
                    pass
            self.peak = max(self.peak, total)
            time.sleep(interval)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


# scripts/train_football.sh's v1 recipe, the settings that cost learner and worker time.
SMALL_RECIPE = {"env_version": 1, "ppo.epochs": 4, "ppo.gamma": 0.995, "critic.per_term": True,
                "rollout.envs_per_worker": 8, "torch_threads": 1, "styles.eval_share": 0.5, "rollout.overlap": True}


def interleaved(scenario: str, raw_target, rounds: int, raw_seconds: float, updates: int, batch_size: int,
                run_dir: str, extra: dict | None = None) -> dict:
    """Raw-engine slices and training slices in turn: raw, train, raw, train, ..., raw.

    The VM's speed drifts by 10-40% from minute to minute, so each training slice is
    compared with the mean of the raw slices just before and after it; the ratio is
    the mean over the slices. Each slice's first update is left out of its time (it
    starts fresh episodes, the first one the workers too); the workers idle while the
    raw engine runs.
    """
    from marl.config import TrainConfig
    from marl.trainer import Trainer

    per_slice = max(updates // rounds, 1) + 1
    config = TrainConfig.for_scenario(scenario, **{
        "updates": per_slice, "rollout.num_workers": 2, "rollout.batch_size": batch_size,
        "checkpoint_every": per_slice * rounds, **(extra or {}),
    })
    raws, slices = [raw_throughput(raw_target, raw_seconds)], []
    with PeakMemory() as memory:
        trainer = Trainer(config, run_dir, tensorboard=False)
        try:
            for index in range(rounds):
                done = len(trainer.history)
                trainer.config.updates = per_slice * (index + 1)
                trainer.run(progress=False)
                slices.append(trainer.history[done + 1:])
                raws.append(raw_throughput(raw_target, raw_seconds))
        finally:
            trainer.close()
    trained, ratios = [], []
    for index, timed in enumerate(slices):
        seconds = sum(h.seconds for h in timed)
        trained.append(sum(h.agent_steps for h in timed) / seconds)
        ratios.append(trained[-1] / ((raws[index] + raws[index + 1]) / 2))
    timed = [h for part in slices for h in part]
    seconds = sum(h.seconds for h in timed)
    return {"raw": raws, "trained": trained, "ratios": ratios, "peak": memory.peak,
            "learning": sum(h.learn_seconds for h in timed) / seconds,
            "waiting": sum(h.wait_seconds for h in timed) / seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0,
                        help="raw-engine measurement per scenario, split over the raw slices")
    parser.add_argument("--updates", type=int, default=6, help="timed updates per scenario, split over the rounds")
    parser.add_argument("--rounds", type=int, default=3, help="training slices, each between two raw-engine slices")
    parser.add_argument("--batch-size", type=int, default=8192, help="agent transitions per update")
    parser.add_argument("--run-dir", default=None,
                        help="where the training runs write (default: a fresh temporary folder, removed after)")
    parser.add_argument("--only", choices=["grf-5v5", "highway", "grf-single-player"], default=None,
                        help="measure one scenario")
    parser.add_argument("--single-player-envs", type=int, default=SMALL_RECIPE["rollout.envs_per_worker"],
                        help="envs per worker in the single-player training")
    parser.add_argument("--no-overlap", action="store_true",
                        help="single-player training without overlapped collection (the workers wait for each update)")
    args = parser.parse_args()
    small = {**SMALL_RECIPE, "rollout.envs_per_worker": args.single_player_envs}
    if args.no_overlap:
        small.update({"rollout.overlap": False, "torch_threads": 2})

    results = {}
    for scenario, raw_target, name, batch, extra in (
            ("grf-5v5", _raw_football, "train_vs_raw_engine", args.batch_size, None),
            ("highway", _raw_highway, "train_vs_raw_engine_highway", args.batch_size, None),
            ("grf-single-player", _raw_single_player, "train_vs_raw_engine_single_player", 4096, small)):
        if args.only and scenario != args.only:
            continue
        with tempfile.TemporaryDirectory(prefix="lcmsp-bench-train-") as scratch:
            m = interleaved(scenario, raw_target, args.rounds, args.seconds / (args.rounds + 1), args.updates, batch,
                            f"{args.run_dir or scratch}/{scenario}", extra)
        raw = np.mean(m["raw"])
        print(f"{scenario}: raw engine, 2 processes, random actions: {raw:9.1f} agent transitions/s "
              f"(slices: {', '.join(f'{r:.0f}' for r in m['raw'])})")
        print(f"{scenario}: training, 2 workers, updates included:   {np.mean(m['trained']):9.1f} agent transitions/s "
              f"(slices: {', '.join(f'{t:.0f}' for t in m['trained'])})")
        print(f"{scenario}: training / raw engine, by slice: {', '.join(f'{r:.3f}' for r in m['ratios'])}")
        print(f"{scenario}: share of the training time in PPO updates: {m['learning']:.2f}, "
              f"waiting for the workers: {m['waiting']:.2f}")
        print(f"{scenario}: peak memory of learner + workers: {m['peak'] / 2**30:.2f} GiB")
        results[name] = float(np.mean(m["ratios"]))
    for name, ratio in results.items():
        print(f"RESULT {name} {ratio:.3f}")


if __name__ == "__main__":
    main()
