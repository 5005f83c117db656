"""What every policy offers to the product: observations of the live agents in, actions out.

Observations are what the env gives: every scenario's ``ParallelEnv`` gives
``{agent: {"observation", "action_mask", "style"}}`` (:mod:`envs.scenarios`);
the gymnasium highway env's flat vector (features, then the style) is taken as
``{"ego": observation_vector}``. A policy answers one action per agent.
:func:`marl.observations.observation_arrays` reads either form into the network's arrays.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol

import numpy as np

from envs.scenarios import get_scenario

HIGHWAY_AGENT = "ego"


class Policy(Protocol):
    """``act(..., deterministic=True)`` takes the most likely actions, ``False`` samples, and ``None`` (the
    default) lets the policy choose: a trained policy acts as its file says (``marl.checkpoint.ACTING``)."""

    scenario: str

    def act(self, observations: Mapping[str, Any], *, deterministic: bool | None = None) -> dict[str, int]: ...


class RandomPolicy:
    """Uniform over each agent's legal actions: the baseline an untrained policy is compared with."""

    def __init__(self, scenario: str, seed: int | None = None) -> None:
        self.scenario = scenario
        self._n_actions = get_scenario(scenario).n_actions  # an unknown name raises
        self._rng = np.random.default_rng(seed)

    def act(self, observations: Mapping[str, Any], *, deterministic: bool | None = None) -> dict[str, int]:
        actions = {}
        for agent, obs in observations.items():
            if isinstance(obs, Mapping) and "action_mask" in obs:
                legal = np.flatnonzero(obs["action_mask"])
            else:
                legal = np.arange(self._n_actions)
            actions[agent] = int(legal[0] if deterministic else self._rng.choice(legal))
        return actions


class TeacherPolicy:
    """The scenario's scripted teacher (:attr:`envs.scenarios.Scenario.teacher`) as a policy, for every agent it is
    asked for (in 5v5 each team from its own side): it reads the env's state, so :func:`marl.play.play` hands it
    the env at each reset (``on_reset``)."""

    def __init__(self, scenario: str) -> None:
        from marl.imitation import load_teacher

        self.scenario = scenario
        self.teacher = load_teacher(scenario)
        spec = get_scenario(scenario)
        self.env_version = max(spec.versions) if spec.teacher_version is None else spec.check_version(spec.teacher_version)
        """The env version it is evaluated on (it reads the simulation, not the observation; the scenario names
        the version when a later one alters the actions, as highway v3's shield does)."""
        self._env: Any = None

    def on_reset(self, env: Any) -> None:
        self._env = env
        self.teacher.reset()

    def act(self, observations: Mapping[str, Any], *, deterministic: bool | None = None) -> dict[str, int]:
        if self._env is None:
            raise RuntimeError("the teacher acts on an env it was given: play it with marl.play.play")
        from marl.imitation import teacher_actions

        agents = list(self._env.possible_agents)
        actions = teacher_actions(self.teacher, self._env, len(agents))
        return {agent: int(actions[agents.index(agent)]) for agent in observations}


def load_policy(source: str, scenario: str, seed: int | None = None, torch_threads: int | None = 1) -> Policy:
    """``"random"``, ``"teacher"`` (the scenario's scripted teacher), or the path of a checkpoint written by
    ``lcmsp train`` or ``lcmsp imitate``.

    A trained policy acts for a handful of agents at a time, which one thread
    does fastest: with more, torch's threads contend with the envs and other
    processes (on a busy 2-core machine a 100-step highway episode took 3.7 s
    instead of 1.2 s). So loading one sets ``torch.set_num_threads(torch_threads)``
    for the process; pass None to leave torch's setting alone.
    """
    if source == "random":
        return RandomPolicy(scenario, seed)
    if source == "teacher":
        return TeacherPolicy(scenario)
    from marl.checkpoint import load_inference_policy

    if torch_threads is not None:
        import torch

        torch.set_num_threads(torch_threads)
    return load_inference_policy(source, scenario)


def acting_of(source: str, deterministic: bool | None = None) -> str:
    """How the policy ``source`` (as :func:`load_policy` takes it) acts when played with ``deterministic``:
    ``greedy`` or ``sample`` (``None``: the policy file's own setting, ``marl.checkpoint.ACTING``), ``sample at
    temperature T`` for a file that samples at another temperature than 1, ``scripted`` for the teacher. For
    report headers."""
    if source == "teacher":
        return "scripted"
    if source == "random":
        return "greedy" if deterministic else "sample"
    from marl.checkpoint import check_acting, check_temperature, load_file

    meta = load_file(source)["meta"]
    acting = check_acting(meta.get("acting", "sample"), source) if deterministic is None else (
        "greedy" if deterministic else "sample")
    temperature = check_temperature(meta.get("temperature", 1.0), source)
    return f"sample at temperature {temperature:g}" if acting == "sample" and temperature != 1.0 else acting
