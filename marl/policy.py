"""What every policy offers to the product: observations of the live agents in, actions out.

Observations are what the env gives: for the football envs the PettingZoo dict
``{agent: {"observation", "action_mask", "style"}}``; for the highway env
``{"ego": observation_vector}``. A policy answers one action per agent.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol

import numpy as np

from envs.styles import get_spec

HIGHWAY_AGENT = "ego"
_HIGHWAY_ACTIONS = 5


class Policy(Protocol):
    scenario: str

    def act(self, observations: Mapping[str, Any], *, deterministic: bool = False) -> dict[str, int]: ...


class RandomPolicy:
    """Uniform over each agent's legal actions: the baseline an untrained policy is compared with."""

    def __init__(self, scenario: str, seed: int | None = None) -> None:
        get_spec(scenario)  # validates the name
        self.scenario = scenario
        self._rng = np.random.default_rng(seed)

    def act(self, observations: Mapping[str, Any], *, deterministic: bool = False) -> dict[str, int]:
        actions = {}
        for agent, obs in observations.items():
            if isinstance(obs, Mapping) and "action_mask" in obs:
                legal = np.flatnonzero(obs["action_mask"])
            else:
                legal = np.arange(_HIGHWAY_ACTIONS)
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
