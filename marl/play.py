"""The one episode loop: a policy plays an env, and hooks watch or steer it.

``play(env, policy, hooks)`` runs one episode of any scenario's ``ParallelEnv``
(highway's one-agent view included, ``envs.highway.parallel``). Evaluation,
``lcmsp instruct``, ``lcmsp match``, the demo and the coach console all play
through it; what differs between them is their hooks:

* :meth:`Hook.on_reset` sees the first observations;
* :meth:`Hook.before_step` runs before each step and may steer the episode,
  e.g. ``env.set_style`` when an instruction arrives: the observations the
  policy then acts on carry the new style at once;
* :meth:`Hook.after_step` sees each :class:`Transition` (a replay recorder,
  live metrics, a stream to a browser);
* :meth:`Hook.should_stop` ends the episode early (a restart button);
* :meth:`Hook.on_end` sees the :class:`PlayResult`.

Training does not step through this loop: its workers step many envs at
once in lock-step (``marl.adapters``), which one-episode hooks cannot express.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping


@dataclass
class Transition:
    """One step: what the policy did and what the env answered."""

    step: int
    """Steps played so far, this one included (1 after the first step)."""
    actions: dict[str, int]
    observations: dict[str, Any]
    rewards: dict[str, float]
    terminations: dict[str, bool]
    truncations: dict[str, bool]
    infos: dict[str, Any]


@dataclass
class PlayResult:
    """How an episode went."""

    steps: int
    ended: bool
    """The episode reached its end (False: stopped by ``max_steps`` or a hook)."""
    returns: dict[str, float] = field(default_factory=dict)
    """Each agent's summed reward."""


class Hook:
    """Watches or steers an episode; override the methods you need."""

    def on_reset(self, env: Any, observations: Mapping[str, Any], infos: Mapping[str, Any]) -> None:
        """The episode started."""

    def before_step(self, env: Any, step: int, observations: Mapping[str, Any]) -> None:
        """``step`` steps have been played; the next one is about to be. May change the env's styles."""

    def after_step(self, env: Any, transition: Transition) -> None:
        """A step was played."""

    def should_stop(self, step: int) -> bool:
        """Whether to end the episode now, before step ``step + 1``."""
        return False

    def on_end(self, env: Any, result: PlayResult) -> None:
        """The episode ended or was stopped."""


def play(env: Any, policy: Any, hooks: Iterable[Hook] = (), *, seed: int | None = None,
         options: Mapping[str, Any] | None = None, max_steps: int | None = None,
         deterministic: bool | None = None) -> PlayResult:
    """Reset ``env`` and let ``policy`` play one episode (see the module docstring).

    ``options`` go to ``env.reset`` (e.g. ``{"styles": {"team_0": style}}``);
    ``max_steps`` cuts the episode after that many steps; ``deterministic`` goes to ``policy.act``
    (None: the policy's own way of acting).
    """
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be at least 1, got {max_steps}")
    hooks = list(hooks)
    observations, infos = env.reset(seed=seed, options=dict(options) if options else None)
    if hasattr(policy, "on_reset"):  # a policy that reads the env itself (marl.policy.TeacherPolicy)
        policy.on_reset(env)
    for hook in hooks:
        hook.on_reset(env, observations, infos)
    returns: dict[str, float] = dict.fromkeys(observations, 0.0)
    steps = 0
    while env.agents:
        if (max_steps is not None and steps >= max_steps) or any(hook.should_stop(steps) for hook in hooks):
            break
        for hook in hooks:
            hook.before_step(env, steps, observations)
        if hooks:
            _refresh_styles(env, observations)
        actions = policy.act(observations, deterministic=deterministic)
        observations, rewards, terminations, truncations, infos = env.step(actions)
        steps += 1
        for agent, reward in rewards.items():
            returns[agent] = returns.get(agent, 0.0) + float(reward)
        if hooks:
            transition = Transition(steps, actions, observations, rewards, terminations, truncations, infos)
            for hook in hooks:
                hook.after_step(env, transition)
    result = PlayResult(steps, not env.agents, returns)
    for hook in hooks:
        hook.on_end(env, result)
    return result


def _refresh_styles(env: Any, observations: Mapping[str, Any]) -> None:
    """A hook may have changed styles: the policy must act on the styles the env now has."""
    style_of = getattr(env, "style", None)
    if style_of is None:
        return
    for agent, observation in observations.items():
        if isinstance(observation, dict) and "style" in observation:
            observation["style"] = style_of(agent)
