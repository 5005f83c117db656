"""Typed configuration of training, one dataclass per component (paper Table 6 defaults).

``TrainConfig.for_scenario(name)`` fills the defaults of the scenario's family
(GRF or Highway); the CLI overrides any field as ``--ppo.learning_rate 1e-4``.
Derived quantities are computed in one place, here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from envs.scenarios import get_scenario, scenario_names


@dataclass
class PPOConfig:
    """Dual-clip PPO (appendix A.4, Table 6)."""

    learning_rate: float = 5e-5
    """Adam step size."""
    adam_beta1: float = 0.99
    """Adam's first-moment decay (Table 6 uses 0.99)."""
    adam_beta2: float = 0.999
    """Adam's second-moment decay."""
    gamma: float = 0.999
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE's lambda."""
    clip: float = 0.2
    """PPO's ratio clip epsilon."""
    dual_clip: float = 3.0
    """Dual-clip bound c: for negative advantages the objective is at least c * A (Ye et al. 2020)."""
    value_coef: float = 0.5
    """Weight of the value loss."""
    entropy_coef: float = 0.02
    """Weight of the entropy bonus (at the first update, when annealed)."""
    entropy_coef_final: float = 0.0
    """Weight of the entropy bonus after ``entropy_anneal_updates`` updates (linear in between)."""
    entropy_anneal_updates: int = 0
    """Updates over which the entropy weight goes from entropy_coef to entropy_coef_final (0: constant entropy_coef)."""
    teacher_coef: float = 0.0
    """Kickstarting (docs/training.md): weight of the cross-entropy between the policy and the scenario's scripted
    teacher's action at the states the policy visits, added to the loss (0: off; scenarios with a teacher)."""
    teacher_coef_final: float = 0.0
    """Its weight after ``teacher_anneal_updates`` updates (linear in between)."""
    teacher_anneal_updates: int = 0
    """Updates over which the teacher's weight goes from teacher_coef to teacher_coef_final (0: constant teacher_coef)."""
    teacher_balance: float = 0.0
    """Each teacher action's states weighted by its share of the batch's labels to the power -teacher_balance:
    0 the plain cross-entropy, 1 every action the teacher took counts alike (its rare brakes and escapes too)."""
    max_grad_norm: float = 25.0
    """Gradient clipping by global norm."""
    epochs: int = 1
    """Passes over each batch (Table 6: sample reuse about 1)."""
    num_minibatches: int = 4
    """Minibatches per epoch."""
    normalize_advantages: bool = True
    """Standardise advantages per minibatch."""


ADVANTAGE_NORMS = ("sum", "per_term", "power")


@dataclass
class CriticConfig:
    """What the critic predicts (docs/training.md, "Per-term critic")."""

    per_term: bool = False
    """One value head per named reward term, GAE per term, the policy's advantage their sum."""
    advantage_norm: str = "sum"
    """With per_term: "sum" standardises the summed advantage, "per_term" each term's before summing,
    "power" divides each term's by its batch spread to the power advantage_power before summing."""
    advantage_power: float = 0.5
    """The power of "power": 0 is "sum", 1 weighs every term alike."""


@dataclass
class StyleSamplingConfig:
    """How training episodes draw their styles (docs/training.md, "Style sampling")."""

    eval_share: float = 0.0
    """Share of episodes with an evaluation-like style: Floats at 0, 0.5 or 1, one option of each group or none."""
    adaptive_share: float = 0.0
    """Share of episodes that target the setting whose own indicator lags most (from recent training episodes)."""
    attack_start_share: float = 0.0
    """Football curriculum: share of shot-style episodes that start with the ball in the attacking part of the
    pitch (the env's ``attack_start_share``); lower it on resume to anneal to the paper's starts (0)."""
    pass_start_share: float = 0.0
    """Football curriculum: share of pass-style episodes that start with our other players a short pass from
    the first (the env's ``pass_start_share``); lower it on resume to anneal to the paper's starts (0)."""
    traffic_vehicles: int = 0
    """Highway curriculum: other vehicles on the road in training episodes (the env's ``vehicles_count``);
    0 keeps the env's own (50, the paper's). Raise it on resume to anneal to the evaluation traffic."""
    empty_road: bool = False
    """Highway curriculum, first stage: no other vehicle on the road at all (``traffic_vehicles`` stays 0).
    Speed is learnt there, where no crash can pay against it (docs/training.md); resume without it."""


@dataclass
class NetworkConfig:
    """The style-conditioned actor-critic (Figure 8)."""

    hidden: int = 256
    """Width of the state-feature encoders and heads."""
    style_hidden: int = 64
    """Width of the style encoder."""
    layers: int = 2
    """Layers of each encoder."""
    value_norm: bool = False
    """PopArt: the value head predicts each term's return standardised by running statistics, which
    rescale its last layer when they move, and the value loss is taken in those units (docs/training.md)."""


@dataclass
class RolloutConfig:
    """Experience collection."""

    num_workers: int = 2
    """Worker processes stepping envs (0: step them in the learner process)."""
    envs_per_worker: int = 2
    """Envs each worker steps (more amortise each step's forward pass over more agents)."""
    trajectory_length: int = 128
    """Steps per trajectory chunk (GAE runs over a chunk, bootstrapping its end)."""
    batch_size: int = 60_000
    """Agent transitions per update; chunks are collected until there are at least this many."""
    step_timeout_s: float = 2.0
    """A worker whose chunk takes longer than this many seconds per step is restarted (an engine step takes milliseconds)."""
    backend: str = "local"
    """Where workers run: "local" (processes on this machine) or "ray" (Ray actors)."""
    ray_address: str = ""
    """Ray cluster to join with the ray backend ("auto", "ray://head:10001"); empty starts a local Ray."""
    overlap: bool = False
    """Collect each update's chunk while the learner runs the previous update: the workers never wait for the
    learner, and each batch is acted by the weights of one update before those it trains (PPO's ratio is taken
    against the policy that acted; docs/training.md, "Overlapped collection")."""
    restart_at_checkpoint: bool = False
    """Start fresh episodes in every env at each checkpoint, so that a resumed run is step for step the one that
    was never stopped. Off by default: episodes run on across checkpoints (a 5v5 match is 3,000 steps), and a
    resumed run starts fresh ones."""


@dataclass
class SelfPlayConfig:
    """Opponents of the 5v5 learner (section 5.3)."""

    latest_prob: float = 0.5
    """Chance that an episode's opponent is the latest policy itself."""
    builtin_prob: float = 0.2
    """Chance that it is the built-in AI (at one of ``builtin_difficulties``)."""
    builtin_difficulties: tuple[float, ...] = (0.05, 1.0)
    """Built-in AI difficulties to play against."""
    snapshot_every: int = 10
    """Updates between snapshots of the learner added to the pool."""
    pool_size: int = 10
    """Past snapshots kept (oldest dropped)."""
    elo_k: float = 16.0
    """Elo update step."""


@dataclass
class TrainConfig:
    """One training run."""

    scenario: str = "grf-single-player"
    """highway, grf-single-player, grf-two-player or grf-5v5."""
    seed: int = 0
    """Seed of everything: networks, sampling, envs, styles."""
    updates: int = 100
    """PPO updates to run (a resumed run continues to this total)."""
    checkpoint_every: int = 10
    """Updates between checkpoints; envs start fresh episodes at each such boundary, so a run resumed from one repeats exactly."""
    log_every: int = 1
    """Updates between TensorBoard writes."""
    torch_threads: int = 1
    """Threads of the learner's torch."""
    env_version: int = 0
    """Version of the scenario's env to train on (highway: 0 or 1; v0 is what the first shipped policies used)."""
    init_from: str = ""
    """A new run's starting weights: a run folder, checkpoint.pt or policy.pt of the same scenario and network
    (another env version's included). A per-term critic's values are matched by term name; terms the source lacks
    start fresh. The optimizer and the counters start fresh. Empty: random weights."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)
    styles: StyleSamplingConfig = field(default_factory=StyleSamplingConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    rollout: RolloutConfig = field(default_factory=RolloutConfig)
    selfplay: SelfPlayConfig = field(default_factory=SelfPlayConfig)

    @classmethod
    def for_scenario(cls, scenario: str, **overrides: Any) -> "TrainConfig":
        """Table 6's defaults for the scenario's family, then ``overrides`` (dotted names allowed)."""
        config = cls(scenario=get_scenario(scenario).name)
        for name, value in {**get_scenario(scenario).train_defaults, **overrides}.items():
            set_field(config, name, value)
        config.validate()
        return config

    def road_kwargs(self) -> dict[str, int]:
        """The env keyword of the traffic curriculum (``styles.traffic_vehicles``, ``styles.empty_road``), if set."""
        if self.styles.traffic_vehicles > 0 or self.styles.empty_road:
            return {get_scenario(self.scenario).traffic_kwarg: 0 if self.styles.empty_road
                    else self.styles.traffic_vehicles}
        return {}

    def validate(self) -> None:
        scenario = get_scenario(self.scenario)
        positive = {"updates": self.updates, "checkpoint_every": self.checkpoint_every,
                    "rollout.trajectory_length": self.rollout.trajectory_length,
                    "rollout.batch_size": self.rollout.batch_size, "rollout.envs_per_worker": self.rollout.envs_per_worker,
                    "ppo.epochs": self.ppo.epochs, "ppo.num_minibatches": self.ppo.num_minibatches}
        for name, value in positive.items():
            if value < 1:
                raise ValueError(f"{name} must be at least 1, got {value}")
        if self.rollout.backend not in ("local", "ray"):
            raise ValueError(f"rollout.backend must be 'local' or 'ray', got {self.rollout.backend!r}")
        if self.rollout.backend == "ray" and self.rollout.num_workers < 1:
            raise ValueError("the ray backend needs rollout.num_workers of at least 1")
        if self.rollout.num_workers < 0:
            raise ValueError(f"rollout.num_workers must be 0 or more, got {self.rollout.num_workers}")
        if not 0.0 <= self.selfplay.latest_prob + self.selfplay.builtin_prob <= 1.0:
            raise ValueError("selfplay.latest_prob + selfplay.builtin_prob must lie in [0, 1]")
        if self.critic.advantage_norm not in ADVANTAGE_NORMS:
            raise ValueError(f"critic.advantage_norm must be one of {', '.join(ADVANTAGE_NORMS)}, "
                             f"got {self.critic.advantage_norm!r}")
        if not 0.0 <= self.critic.advantage_power <= 1.0:
            raise ValueError(f"critic.advantage_power must lie in [0, 1], got {self.critic.advantage_power}")
        if self.styles.adaptive_share > 0.0 and not scenario.has_criteria:
            raise ValueError(f"styles.adaptive_share needs success criteria, which {self.scenario} has none of "
                             "(paper D.1); use styles.eval_share")
        if not 0.0 <= self.styles.attack_start_share <= 1.0:
            raise ValueError(f"styles.attack_start_share must lie in [0, 1], got {self.styles.attack_start_share}")
        if not 0.0 <= self.styles.pass_start_share <= 1.0:
            raise ValueError(f"styles.pass_start_share must lie in [0, 1], got {self.styles.pass_start_share}")
        if self.styles.pass_start_share > 0.0 and "pass" not in scenario.spec.names:
            raise ValueError(f"styles.pass_start_share starts pass-style episodes with a teammate nearby, and "
                             f"{self.scenario} has no pass style; leave it at 0")
        if self.styles.traffic_vehicles < 0:
            raise ValueError(f"styles.traffic_vehicles must be 0 (the env's own traffic) or more, "
                             f"got {self.styles.traffic_vehicles}")
        if self.styles.empty_road and self.styles.traffic_vehicles > 0:
            raise ValueError(f"styles.empty_road leaves no other vehicle on the road, but styles.traffic_vehicles "
                             f"asks for {self.styles.traffic_vehicles}; set one of them")
        if (self.styles.traffic_vehicles > 0 or self.styles.empty_road) and scenario.traffic_kwarg is None:
            raise ValueError(f"styles.traffic_vehicles and styles.empty_road set the number of other vehicles on the "
                             f"road, which {self.scenario} has no setting for; leave them at 0 and false")
        shares = (self.styles.eval_share, self.styles.adaptive_share)
        if min(shares) < 0.0 or sum(shares) > 1.0:
            raise ValueError(f"styles.eval_share and styles.adaptive_share must be >= 0 with a sum of at most 1, "
                             f"got {shares[0]} and {shares[1]}")
        if min(self.ppo.teacher_coef, self.ppo.teacher_coef_final) < 0.0:
            raise ValueError(f"ppo.teacher_coef and ppo.teacher_coef_final must be 0 or more, "
                             f"got {self.ppo.teacher_coef} and {self.ppo.teacher_coef_final}")
        if not 0.0 <= self.ppo.teacher_balance <= 1.0:
            raise ValueError(f"ppo.teacher_balance must lie in [0, 1], got {self.ppo.teacher_balance}")
        if self.uses_teacher and scenario.teacher is None:
            have = [name for name in scenario_names() if get_scenario(name).teacher is not None]
            raise ValueError(f"ppo.teacher_coef asks for {self.scenario}'s scripted teacher, and it has none; "
                             f"scenarios with one: {', '.join(have)}. Leave ppo.teacher_coef at 0")
        scenario.check_version(self.env_version)

    @property
    def uses_teacher(self) -> bool:
        """Whether any update of the run weighs the teacher's actions (kickstarting)."""
        return self.ppo.teacher_coef > 0.0 or (self.ppo.teacher_anneal_updates > 0 and self.ppo.teacher_coef_final > 0.0)

    def teacher_coef_at(self, update: int) -> float:
        """The teacher's weight at update number ``update`` (0-based), after its linear schedule."""
        ppo = self.ppo
        return _linear(ppo.teacher_coef, ppo.teacher_coef_final, ppo.teacher_anneal_updates, update)

    def entropy_coef_at(self, update: int) -> float:
        """The entropy weight of update number ``update`` (0-based), after its linear schedule."""
        ppo = self.ppo
        return _linear(ppo.entropy_coef, ppo.entropy_coef_final, ppo.entropy_anneal_updates, update)

    @property
    def num_envs(self) -> int:
        return max(self.rollout.num_workers, 1) * self.rollout.envs_per_worker

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "TrainConfig":
        data = dict(data)
        sections = {"ppo": PPOConfig, "critic": CriticConfig, "styles": StyleSamplingConfig, "network": NetworkConfig,
                    "rollout": RolloutConfig, "selfplay": SelfPlayConfig}
        for name, section in sections.items():
            values = dict(data.get(name, {}))
            if name == "selfplay" and "builtin_difficulties" in values:
                values["builtin_difficulties"] = tuple(values["builtin_difficulties"])
            data[name] = section(**values)
        return cls(**data)


def _linear(start: float, final: float, updates: int, update: int) -> float:
    """``start`` moved linearly to ``final`` over ``updates`` updates, then ``final`` (``updates`` <= 0: ``start``)."""
    if updates <= 0:
        return start
    progress = min(max(update, 0) / updates, 1.0)
    return start + progress * (final - start)


def field_types(config: TrainConfig) -> dict[str, type]:
    """Every overridable field as ``section.name`` (or ``name``) -> its type."""
    out: dict[str, type] = {}
    hints = {f.name: f for f in dataclasses.fields(config)}
    for name, spec in hints.items():
        value = getattr(config, name)
        if dataclasses.is_dataclass(value):
            for sub in dataclasses.fields(value):
                out[f"{name}.{sub.name}"] = type(getattr(value, sub.name))
        else:
            out[name] = type(value)
    return out


def set_field(config: TrainConfig, dotted: str, value: Any) -> None:
    """Set ``section.name`` from a value or its command-line text, converting to the field's type."""
    types = field_types(config)
    if dotted not in types:
        raise ValueError(f"unknown config field {dotted!r}; known: {', '.join(sorted(types))}")
    kind = types[dotted]
    if isinstance(value, str) and kind is not str:
        try:
            if kind is bool:
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError
                value = value.lower() in ("true", "1", "yes")
            elif kind is tuple:
                value = tuple(float(v) for v in value.split(",") if v)
            else:
                value = kind(value)
        except ValueError:
            raise ValueError(f"config field {dotted} takes a {kind.__name__}, got {value!r}") from None
    target = config
    parts = dotted.split(".")
    for part in parts[:-1]:
        target = getattr(target, part)
    setattr(target, parts[-1], value)
