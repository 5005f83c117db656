"""Running one evaluation episode: a policy under a fixed style, recorded as plain JSON.

An :class:`EpisodeJob` says what to run (scenario, style, seed, the target it
will be judged against, and tags naming the study and instruction it belongs
to); :class:`EpisodeRunner` runs it and returns an :class:`EpisodeRecord`
holding the environment's own episode stats (:mod:`lcmsp.evaluation.metrics`).
Nothing is judged here, so a report can judge saved records again.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from envs.scenarios import Scenario, get_scenario
from marl.play import Hook, play

OPPONENTS = ("builtin_ai", "policy")


@dataclass(frozen=True)
class RunConfig:
    """How every episode of a study is played."""

    policy: str = "random"
    """``random`` or a checkpoint path, loaded with :func:`marl.policy.load_policy`."""
    max_steps: int | None = None
    """Cut each episode after this many steps (None: play it to its end); stats cover the steps played."""
    deterministic: bool | None = None
    """True: the policy's most likely actions; False: sampled; None: as the policy file says (``acting``)."""
    opponent: str = "builtin_ai"
    """5v5 only: ``builtin_ai`` (gfootball's AI) or ``policy`` (the same policy under a random style, D.4.3)."""
    opponent_difficulty: float = 0.05
    """Difficulty of the built-in AI, in [0, 1]."""
    env_version: int | None = None
    """Version of the scenario's env; None: the one a trained policy was trained on (0 for ``random``)."""

    def __post_init__(self) -> None:
        if self.max_steps is not None and self.max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {self.max_steps}")
        if self.opponent not in OPPONENTS:
            raise ValueError(f"opponent must be one of {', '.join(OPPONENTS)}, got {self.opponent!r}")
        if not 0.0 <= self.opponent_difficulty <= 1.0:
            raise ValueError(f"opponent_difficulty must be in [0, 1], got {self.opponent_difficulty}")


@dataclass(frozen=True)
class EpisodeJob:
    """One episode to play."""

    index: int
    scenario: str
    study: str
    """Which evaluation it serves: execution, indicators, combinations, extremes, sweep, tactics."""
    style: tuple[float, ...]
    seed: int
    """The study seed (mean and std are taken over these)."""
    episode: int
    """Episode number within its seed and key."""
    env_seed: int
    target: Mapping[str, float] | None = None
    """What it is judged against (an instruction's label), or None when only measured."""
    tags: Mapping[str, Any] = field(default_factory=dict)
    """Grouping keys: translator, instruction_id, type, set, tactic, param, value, label."""

    def __post_init__(self) -> None:
        get_scenario(self.scenario).spec.validate(self.style)


@dataclass
class EpisodeRecord:
    """A played episode: its job, how long it ran and the environment's stats."""

    job: EpisodeJob
    steps: int
    cut_short: bool
    """Stopped by ``max_steps`` before the episode ended."""
    stats: dict[str, Any]
    side: str | None = None
    """Football: where our team played (``left``/``right``)."""

    def to_json(self) -> dict:
        job = asdict(self.job)
        job["style"] = [round(float(v), 6) for v in self.job.style]
        job["target"] = dict(self.job.target) if self.job.target is not None else None
        job["tags"] = dict(self.job.tags)
        return {"job": job, "steps": self.steps, "cut_short": self.cut_short, "stats": self.stats, "side": self.side}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "EpisodeRecord":
        try:
            job = dict(data["job"])
            job["style"] = tuple(float(v) for v in job["style"])
            return cls(EpisodeJob(**job), int(data["steps"]), bool(data["cut_short"]), dict(data["stats"]), data.get("side"))
        except (KeyError, TypeError) as error:
            raise ValueError(f"not an episode record ({error})") from None


def episode_seed(seed: int, key: str, episode: int) -> int:
    """The environment seed of one episode: the same for every translator, so they meet the same starts."""
    return int(np.random.SeedSequence([int(seed), zlib.crc32(key.encode()), int(episode)]).generate_state(1)[0] >> 1)


StepHook = Callable[[Any, int], None]
"""Called with (env, step) after reset (step 0) and after every step, e.g. to record a replay."""


class _StepCallback(Hook):
    """A :data:`StepHook` as a :class:`marl.play.Hook`."""

    def __init__(self, callback: StepHook) -> None:
        self.callback = callback

    def on_reset(self, env, observations, infos) -> None:
        self.callback(env, 0)

    def after_step(self, env, transition) -> None:
        self.callback(env, transition.step)


class EpisodeRunner:
    """Plays jobs, keeping one environment and policy per scenario alive between episodes.

    ``render``: build the envs with ``render_mode="rgb_array"`` (replays), frames
    ``render_width`` pixels wide where the env lets the width be set.
    """

    def __init__(self, config: RunConfig, render: bool = False, render_width: int | None = None) -> None:
        self.config = config
        self._render = render
        self._render_width = render_width
        self._envs: dict[Any, Any] = {}
        self._policies: dict[str, Any] = {}

    def run(self, job: EpisodeJob, hook: StepHook | None = None) -> EpisodeRecord:
        scenario = get_scenario(job.scenario)
        policy = self._policy(job)
        env = self._env(scenario, self._version(policy))
        team = scenario.learner_team
        # 5v5 against the policy: team_1's style is drawn by the env from the reset seed.
        options = {"styles": {team: np.asarray(job.style, dtype=np.float32)}}
        result = play(env, policy, [_StepCallback(hook)] if hook else [], seed=job.env_seed, options=options,
                      max_steps=self.config.max_steps, deterministic=self.config.deterministic)
        side = env.team_side(team) if hasattr(env, "team_side") else None
        return EpisodeRecord(job, result.steps, not result.ended, scenario.stats(env, team), side)

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()

    # ---------------------------------------------------------------- private
    def _policy(self, job: EpisodeJob):
        from marl.policy import load_policy

        if self.config.policy == "random":
            # Seeded per episode, so results do not depend on how jobs are spread over workers.
            return load_policy("random", job.scenario, seed=job.env_seed)
        if job.scenario not in self._policies:
            self._policies[job.scenario] = load_policy(self.config.policy, job.scenario)
        return self._policies[job.scenario]

    def _version(self, policy) -> int:
        if self.config.env_version is not None:
            return self.config.env_version
        return int(getattr(policy, "env_version", 0))

    def _env(self, scenario: Scenario, version: int = 0):
        env = self._envs.get((scenario.name, version))
        if env is None:
            kwargs = scenario.env_kwargs(opponent=self.config.opponent, opponent_difficulty=self.config.opponent_difficulty,
                                         render=self._render, render_width=self._render_width)
            env = self._envs[(scenario.name, version)] = scenario.make_env(version, **kwargs)
        return env
