"""What every policy offers to the product: observations of the live agents in, actions out.

Observations are what the env gives: every scenario's ``ParallelEnv`` gives
``{agent: {"observation", "action_mask", "style"}}`` (:mod:`envs.scenarios`);
the gymnasium highway env's flat vector (features, then the style) is taken as
``{"ego": observation_vector}``. A policy answers one action per agent.
:func:`observation_arrays` reads either form into the network's arrays.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol

import numpy as np

from envs.scenarios import get_scenario

HIGHWAY_AGENT = "ego"


class Policy(Protocol):
    scenario: str

    def act(self, observations: Mapping[str, Any], *, deterministic: bool = False) -> dict[str, int]: ...


class RandomPolicy:
    """Uniform over each agent's legal actions: the baseline an untrained policy is compared with."""

    def __init__(self, scenario: str, seed: int | None = None) -> None:
        self.scenario = scenario
        self._n_actions = get_scenario(scenario).n_actions  # an unknown name raises
        self._rng = np.random.default_rng(seed)

    def act(self, observations: Mapping[str, Any], *, deterministic: bool = False) -> dict[str, int]:
        actions = {}
        for agent, obs in observations.items():
            if isinstance(obs, Mapping) and "action_mask" in obs:
                legal = np.flatnonzero(obs["action_mask"])
            else:
                legal = np.arange(self._n_actions)
            actions[agent] = int(legal[0] if deterministic else self._rng.choice(legal))
        return actions


def load_policy(source: str, scenario: str, seed: int | None = None, torch_threads: int | None = 1) -> Policy:
    """``"random"``, or the path of a checkpoint written by ``lcmsp train``.

    A trained policy acts for a handful of agents at a time, which one thread
    does fastest: with more, torch's threads contend with the envs and other
    processes (on a busy 2-core machine a 100-step highway episode took 3.7 s
    instead of 1.2 s). So loading one sets ``torch.set_num_threads(torch_threads)``
    for the process; pass None to leave torch's setting alone.
    """
    if source == "random":
        return RandomPolicy(scenario, seed)
    from marl.checkpoint import load_inference_policy

    if torch_threads is not None:
        import torch

        torch.set_num_threads(torch_threads)
    return load_inference_policy(source, scenario)


def observation_arrays(observations: Mapping[str, Any], style_dim: int, n_actions: int):
    """The agents' observations as ``(agents, obs, style, mask, ids)`` arrays, one row per agent.

    An observation is the env's dict (``observation``, ``style``, ``action_mask``) or a flat vector
    whose last ``style_dim`` values are the style (every action legal). An agent's id is its number
    within its team (``team_0_player_2`` -> 2; ``ego`` -> 0).
    """
    agents = list(observations)
    if isinstance(observations[agents[0]], Mapping):
        obs = np.stack([np.asarray(observations[a]["observation"], dtype=np.float32) for a in agents])
        style = np.stack([np.asarray(observations[a]["style"], dtype=np.float32) for a in agents])
        mask = np.stack([observations[a]["action_mask"] for a in agents]).astype(bool)
    else:
        rows = np.stack([np.asarray(observations[a], dtype=np.float32) for a in agents])
        obs, style = rows[:, :-style_dim], rows[:, -style_dim:]
        mask = np.ones((len(agents), n_actions), dtype=bool)
    ids = np.array([_agent_number(a) for a in agents], dtype=np.int64)
    return agents, obs, style, mask, ids


def _agent_number(agent: str) -> int:
    _, _, number = agent.rpartition("_player_")
    return int(number) if number.isdigit() else 0

