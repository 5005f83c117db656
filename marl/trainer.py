"""The training loop: collect, update, log, checkpoint, resume.

Each update collects chunks until ``rollout.batch_size`` agent transitions
are gathered, then runs one dual-clip PPO update. Every ``checkpoint_every``
updates ``checkpoint.pt`` / ``policy.pt`` are written atomically; they are
also written when the run ends or is interrupted (Ctrl-C). The envs start
fresh episodes (a *boundary*) when the run starts or resumes; episodes run
on across checkpoints. ``resume=True`` continues from ``checkpoint.pt`` with
the same weights, optimizer, RNG states, opponent pool and counters, and
fresh episodes. With ``rollout.restart_at_checkpoint`` every checkpoint is
a boundary too, and a run resumed from one is step for step the one that
was never stopped (tested). An interruption before any update finished
since the last checkpoint keeps that checkpoint. A resume keeps the stored
settings except ``RESUMABLE_CHANGES`` and refuses any other change.

With ``rollout.overlap`` the workers collect the next update's first chunk
while the learner runs this one (never across a restart boundary, nor past
the last update), so each batch is acted by weights one update old.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from envs.scenarios import get_scenario
from envs.styles import get_spec
from marl.checkpoint import (CHECKPOINT, POLICY, PREVIOUS_CHECKPOINT, atomic_save, load_resume_checkpoint,
                             network_meta, save_policy, warm_start)
from marl.config import TrainConfig, set_field
from marl.networks import StyleActorCritic
from marl.ppo import Batch, LossStats, advantage_shares, make_optimizer, ppo_update
from marl.collector import Collector
from marl.selfplay import OpponentPool
from marl.style_sampling import LagTracker


@dataclass
class UpdateLog:
    """What one update did; the trainer writes it to TensorBoard and keeps it in ``history``."""

    update: int
    env_steps: int
    agent_steps: int
    steps_per_s: float
    seconds: float  # wall time of the update, collection included
    loss: LossStats
    episodes: int
    mean_return: float | None
    term_returns: dict[str, float] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    style_metrics: dict[str, float] = field(default_factory=dict)
    """Each style's indicator, mean over episodes with the style on minus off (``metric|param_high_minus_low``),
    over the episodes that started from the scenario's own starts (a curriculum's starts depend on the style)."""
    opponents: dict[str, dict[str, float]] = field(default_factory=dict)
    learner_rating: float | None = None
    """The learner's Elo-style rating against its pool (self-play only)."""
    learn_seconds: float = 0.0
    """The part of ``seconds`` spent in the PPO update (the workers wait meanwhile, unless ``rollout.overlap``)."""
    advantage_shares: dict[str, float] = field(default_factory=dict)
    """Per-term critic: each term's share of the policy advantage's variance over the batch
    (:func:`marl.ppo.advantage_shares`)."""
    collect_seconds: float = 0.0
    """Time spent collecting: from handing work to the workers to the last answer (with ``rollout.overlap``
    it began during the update before)."""
    wait_seconds: float = 0.0
    """The part of ``seconds`` the learner waited for the workers' answers."""
    behaviour_lag: float = 0.0
    """Updates between the weights that acted the batch and those it trained (0; 1 with ``rollout.overlap``)."""
    worker_busy: float | None = None
    """The workers' mean share of ``collect_seconds`` spent on their own part; the rest they waited for the
    slowest worker or for the hand-off (None when no worker answered)."""
    dropped_envs: int = 0
    """Envs whose steps of this update were dropped because their worker failed and was restarted."""


# Settings a resumed run may change: how far it goes, where and how it collects, the curricula (which starts,
# how much traffic, which styles new episodes draw, which opponents new 5v5 matches draw), and how the policy's
# advantage weighs the critic's terms (the networks stay the same). An adaptive share turned on at a resume
# starts its success record afresh.
RESUMABLE_CHANGES = ("updates", "log_every", "torch_threads", "rollout.step_timeout_s", "rollout.backend",
                     "rollout.ray_address", "rollout.overlap",
                     "styles.attack_start_share", "styles.pass_start_share", "styles.traffic_vehicles", "styles.empty_road",
                     "styles.eval_share", "styles.adaptive_share",
                     "selfplay.latest_prob", "selfplay.builtin_prob", "selfplay.builtin_difficulties",
                     "critic.advantage_norm", "critic.advantage_power")


def _flat(config: TrainConfig) -> dict[str, object]:
    out = {}
    for name, value in config.to_dict().items():
        if isinstance(value, dict):
            out.update({f"{name}.{sub}": v for sub, v in value.items()})
        else:
            out[name] = value
    return out


def resumed_config(stored: dict, requested: TrainConfig, run_dir: str | Path) -> TrainConfig:
    """The checkpoint's config with ``requested``'s values of ``RESUMABLE_CHANGES``; any other change is refused."""
    config = TrainConfig.from_dict(stored)
    old, new = _flat(config), _flat(requested)
    changed = [name for name in new if name not in RESUMABLE_CHANGES and new[name] != old.get(name)]
    if changed:
        differences = "; ".join(f"{name} was {old.get(name)!r}, now {new[name]!r}" for name in changed)
        raise ValueError(f"--resume: the run in {run_dir} was started with other settings ({differences}). "
                         f"A resumed run keeps its settings; only {', '.join(RESUMABLE_CHANGES)} may change. "
                         "Start a new run folder to train with these settings.")
    for name in RESUMABLE_CHANGES:
        if new[name] != old.get(name) and name not in ("updates", "log_every"):
            print(f"--resume: {name} was {old.get(name)!r}, now {new[name]!r}", file=sys.stderr)
        set_field(config, name, new[name])
    return config


def stored_config(run_dir: str | Path) -> TrainConfig:
    """The config of the checkpoint ``--resume`` continues in ``run_dir`` (the previous one if the newest is damaged)."""
    return TrainConfig.from_dict(load_resume_checkpoint(run_dir)["config"])


class Trainer:
    """One run in ``run_dir``."""

    def __init__(self, config: TrainConfig, run_dir: str | Path, resume: bool = False,
                 env_kwargs: dict | None = None, tensorboard: bool = True) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        saved = None
        if not resume and (self.run_dir / CHECKPOINT).exists():
            raise ValueError(f"{self.run_dir} already holds a run ({CHECKPOINT}); continue it with --resume, "
                             "or give another --run-dir")
        if resume:
            saved = load_resume_checkpoint(self.run_dir)
            config = resumed_config(saved["config"], config, self.run_dir)
        config.validate()
        self.config = config
        torch.set_num_threads(config.torch_threads)
        self.env_kwargs = dict(env_kwargs or {})
        worker_kwargs = {**self.env_kwargs, "env_version": config.env_version}
        if config.styles.eval_share > 0.0:
            worker_kwargs["style_eval_share"] = config.styles.eval_share
        if config.styles.attack_start_share > 0.0:
            worker_kwargs["attack_start_share"] = config.styles.attack_start_share
        if config.styles.pass_start_share > 0.0:
            worker_kwargs["pass_start_share"] = config.styles.pass_start_share
        worker_kwargs.update(config.road_kwargs())
        if config.uses_teacher:
            worker_kwargs["teacher"] = True
        self.lags = None
        if config.styles.adaptive_share > 0.0:
            worker_kwargs["style_adaptive_share"] = config.styles.adaptive_share
            self.lags = LagTracker(config.scenario)
        self.collector = Collector(config.scenario, config.rollout.num_workers, config.rollout.envs_per_worker,
                                   config.seed, worker_kwargs, config.rollout.step_timeout_s,
                                   config.rollout.backend, config.rollout.ray_address)
        c = self.collector
        torch.manual_seed(config.seed)
        self.net = StyleActorCritic(c.obs_dim, c.style_dim, c.n_actions, c.n_ids, c.state_dim, config.network,
                                    c.term_names if config.critic.per_term else None)
        if saved is None and config.init_from:
            terms = warm_start(self.net, config.init_from, config.scenario)
            fresh = f"; fresh values for {', '.join(terms['fresh'])}" if terms["fresh"] else ""
            print(f"init_from: weights of {config.init_from}{fresh}", file=sys.stderr)
        self.optimizer = make_optimizer(self.net, config.ppo)
        self.generator = torch.Generator().manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.pool = OpponentPool(config.selfplay, enabled=get_scenario(config.scenario).self_play)
        self.update = 0
        self.env_steps = 0
        self.history: list[UpdateLog] = []
        self._saved_update: int | None = None  # the update whose state checkpoint.pt holds
        if saved is not None:
            self._restore(saved)
            self._saved_update = self.update
        self._writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.run_dir / "tensorboard"), purge_step=self.update + 1)
        (self.run_dir / "config.json").write_text(json.dumps(config.to_dict(), indent=2))

    # ------------------------------------------------------------ state
    def _state(self) -> dict:
        return {
            "format": 1,
            "config": self.config.to_dict(),
            "meta": self._meta(),
            "network": self.net.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": self.rng.bit_generator.state,
            "pool": self.pool.state_dict(),
            "style_lags": None if self.lags is None else self.lags.state_dict(),
            "update": self.update,
            "env_steps": self.env_steps,
        }

    def _meta(self) -> dict:
        return network_meta(self.net, self.config.scenario, self.config.network, self.collector.state_dim,
                            self.config.env_version)

    def _restore(self, saved: dict) -> None:
        self.net.load_state_dict(saved["network"])
        self.optimizer.load_state_dict(saved["optimizer"])
        self.generator.set_state(saved["generator"])
        torch.set_rng_state(saved["torch_rng"])
        self.rng.bit_generator.state = saved["numpy_rng"]
        self.pool.load_state_dict(saved["pool"])
        if self.lags is not None and saved.get("style_lags"):
            self.lags.load_state_dict(saved["style_lags"])
        self.update = int(saved["update"])
        self.env_steps = int(saved["env_steps"])

    def save(self) -> None:
        # The checkpoint being replaced is kept as checkpoint.prev.pt, unless it holds this same update.
        previous = self.run_dir / PREVIOUS_CHECKPOINT if self._saved_update != self.update else None
        atomic_save(self._state(), self.run_dir / CHECKPOINT, keep_previous=previous)
        self._saved_update = self.update
        meta = self._meta()
        save_policy(self.run_dir / POLICY, self.net, meta, {"update": self.update, "env_steps": self.env_steps,
                                                            "seed": self.config.seed})

    # ------------------------------------------------------------ loop
    def _start_boundary(self) -> None:
        n = self.collector.num_envs
        opponents = [self.pool.sample(self.rng) for _ in range(n)]
        pending = [self.pool.sample(self.rng) for _ in range(n)]
        self.collector.start(self.update, opponents, pending)

    def run(self, progress: bool = True) -> list[UpdateLog]:
        from tqdm import tqdm

        config = self.config
        bar = tqdm(total=config.updates, initial=self.update, desc=f"train {config.scenario}", unit="update",
                   disable=not progress)
        try:
            started = False
            while self.update < config.updates:
                if not started or (config.rollout.restart_at_checkpoint and self.update % config.checkpoint_every == 0):
                    self._start_boundary()
                    started = True
                log = self._one_update()
                self.history.append(log)
                self._log(log)
                bar.update(1)
                bar.set_postfix(ret=f"{log.mean_return:.3f}" if log.mean_return is not None else "-",
                                sps=f"{log.steps_per_s:.0f}")
                if self.pool.enabled and self.update % config.selfplay.snapshot_every == 0:
                    self.pool.add_snapshot(self.update, self.net)
                if self.update % config.checkpoint_every == 0:
                    self.save()
        except KeyboardInterrupt:
            # An interrupted update has already drawn from the RNGs (and may have stepped the optimizer);
            # when checkpoint.pt holds the last finished update, it is exact, so it is kept.
            if self._saved_update != self.update:
                self.save()
            raise
        finally:
            bar.close()
        self.save()
        return self.history

    def _dispatch(self) -> None:
        """Hand the workers the next chunk, acted by the weights as they are now."""
        config = self.config
        self.collector.dispatch(self.net, config.rollout.trajectory_length, config.ppo.gamma, config.ppo.gae_lambda,
                                int(self.rng.integers(2**31)), self.pool.snapshots,
                                lambda: self.pool.sample(self.rng), version=self.update,
                                style_weights=None if self.lags is None else self.lags.weights())

    def _run_ahead(self) -> bool:
        """With ``rollout.overlap``: whether the next update's first chunk may be collected during this update.

        Not past the run's last update, nor across a boundary where the envs start fresh episodes
        (``restart_at_checkpoint``): a run resumed there then repeats the one never stopped.
        """
        config = self.config
        after = self.update + 1  # the update count once this one is done
        if not config.rollout.overlap or after >= config.updates:
            return False
        return not (config.rollout.restart_at_checkpoint and after % config.checkpoint_every == 0)

    def _one_update(self) -> UpdateLog:
        config = self.config
        start = time.perf_counter()
        chunks, transitions, env_steps = [], 0, 0
        while transitions < config.rollout.batch_size:
            if not self.collector.in_flight:
                self._dispatch()
            chunk = self.collector.gather(self.pool.snapshots)
            chunks.append(chunk)
            transitions += chunk.agent_steps
            env_steps += config.rollout.trajectory_length * self.collector.num_envs
            if transitions >= config.rollout.batch_size and self._run_ahead():
                self._dispatch()  # the next update's first chunk is stepped while this one learns
        batch = Batch.concat([c.batch for c in chunks if len(c.batch)])
        if self.net.value_norm and len(batch):
            self.net.update_value_norm(batch.returns)
        self.net.train()
        learn_start = time.perf_counter()
        ppo = dataclasses.replace(config.ppo, entropy_coef=config.entropy_coef_at(self.update),
                                  teacher_coef=config.teacher_coef_at(self.update))
        loss = ppo_update(self.net, self.optimizer, batch, ppo, self.generator, config.critic.advantage_norm,
                          config.critic.advantage_power)
        self.update += 1
        self.env_steps += env_steps
        end = time.perf_counter()
        elapsed = end - start
        log = self._summarise(chunks, loss, transitions, env_steps / elapsed if elapsed else 0.0, elapsed)
        log.learn_seconds = end - learn_start
        if self.net.value_terms and len(batch) > 1:
            shares = advantage_shares(batch.advantages, config.critic.advantage_norm, config.critic.advantage_power)
            log.advantage_shares = {name: float(x) for name, x in zip(self.net.value_terms, shares)}
        log.collect_seconds = sum(c.wall_seconds for c in chunks)
        log.wait_seconds = sum(c.wait_seconds for c in chunks)
        log.behaviour_lag = float(np.mean([self.update - 1 - c.version for c in chunks]))
        busy = sum(float(np.mean(c.worker_seconds)) for c in chunks if c.worker_seconds)
        log.worker_busy = busy / log.collect_seconds if log.collect_seconds > 0 and busy > 0 else None
        log.dropped_envs = sum(c.dropped for c in chunks)
        return log

    def _summarise(self, chunks, loss: LossStats, transitions: int, steps_per_s: float, seconds: float) -> UpdateLog:
        episodes = [(opponent, summary) for chunk in chunks for opponent, summary in chunk.episodes]
        scenario = get_scenario(self.config.scenario)
        learner_team = scenario.learner_team
        returns, terms, metrics = [], {}, {}
        style_metrics: dict[str, list[tuple[float, float]]] = {}
        spec = get_spec(self.config.scenario)
        for opponent, summary in episodes:
            if learner_team not in summary.term_returns:
                continue
            team_terms = summary.term_returns[learner_team]
            returns.append(sum(team_terms.values()))
            for name, value in team_terms.items():
                terms.setdefault(name, []).append(value)
            for name, value in summary.metrics[learner_team].items():
                if isinstance(value, (int, float, bool)):
                    metrics.setdefault(name, []).append(float(value))
            style = summary.style[learner_team]
            if self.lags is not None:
                self.lags.record(style, summary.records[learner_team])
            for param, indicator in scenario.indicators.items():
                metric = indicator.metric
                value = summary.metrics[learner_team].get(metric)
                # A curriculum start depends on the style, which would confound the style's effect.
                if value is not None and not summary.curriculum_start:
                    style_metrics.setdefault(f"{metric}|{param}", []).append((float(style[spec.index(param)]), float(value)))
            if self.pool.enabled:  # 5v5 only, whose summaries always carry the result
                self.pool.record(opponent, summary.result[learner_team])
        split = {}
        for key, pairs in style_metrics.items():
            low = [m for s, m in pairs if s < 0.5]
            high = [m for s, m in pairs if s >= 0.5]
            if low and high:
                split[f"{key}_high_minus_low"] = float(np.mean(high) - np.mean(low))
        opponents = {name: {"win_rate": r.win_rate, "rating": r.rating, "games": r.games}
                     for name, r in self.pool.records.items()}
        return UpdateLog(
            update=self.update, env_steps=self.env_steps, agent_steps=transitions, steps_per_s=steps_per_s,
            seconds=seconds, loss=loss, episodes=len(returns), mean_return=float(np.mean(returns)) if returns else None,
            term_returns={k: float(np.mean(v)) for k, v in terms.items()},
            metrics={k: float(np.mean(v)) for k, v in metrics.items()}, style_metrics=split, opponents=opponents,
            learner_rating=float(self.pool.learner_rating) if self.pool.enabled else None,
        )

    def _log(self, log: UpdateLog) -> None:
        with (self.run_dir / "progress.jsonl").open("a") as file:
            record = {"update": log.update, "env_steps": log.env_steps, "steps_per_s": log.steps_per_s,
                      "seconds": log.seconds, "learn_seconds": log.learn_seconds,
                      "collect_seconds": log.collect_seconds, "wait_seconds": log.wait_seconds,
                      "behaviour_lag": log.behaviour_lag, "worker_busy": log.worker_busy,
                      "dropped_envs": log.dropped_envs,
                      "mean_return": log.mean_return, "episodes": log.episodes, "loss": vars(log.loss),
                      "term_returns": log.term_returns, "metrics": log.metrics, "style_metrics": log.style_metrics,
                      "opponents": log.opponents, "learner_rating": log.learner_rating,
                      "advantage_shares": log.advantage_shares}
            file.write(json.dumps(record) + "\n")
        if self._writer is None or log.update % self.config.log_every:
            return
        w, step = self._writer, log.update
        for name, value in vars(log.loss).items():
            w.add_scalar(f"loss/{name}", value, step)
        w.add_scalar("perf/env_steps_per_s", log.steps_per_s, step)
        if log.worker_busy is not None:
            w.add_scalar("perf/worker_busy", log.worker_busy, step)
        if log.mean_return is not None:
            w.add_scalar("episode/return", log.mean_return, step)
        for name, value in log.term_returns.items():
            w.add_scalar(f"return_terms/{name}", value, step)
        for name, value in log.metrics.items():
            w.add_scalar(f"metrics/{name}", value, step)
        for name, value in log.style_metrics.items():
            w.add_scalar(f"style/{name}", value, step)
        for name, value in log.advantage_shares.items():
            w.add_scalar(f"advantage_share/{name}", value, step)
        for name, values in log.opponents.items():
            w.add_scalar(f"selfplay/{name}/win_rate", values["win_rate"], step)
            w.add_scalar(f"selfplay/{name}/rating", values["rating"], step)
        if self.pool.enabled:
            w.add_scalar("selfplay/learner_rating", self.pool.learner_rating, step)
        w.flush()

    def close(self) -> None:
        self.collector.close()
        if self._writer is not None:
            self._writer.close()
