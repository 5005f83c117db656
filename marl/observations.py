"""Agents' observations as the network's arrays: the one place observations are decoded for acting.

An observation is the env's dict (``observation``, ``style``, ``action_mask``),
as every scenario's ``ParallelEnv`` gives it, or the gymnasium highway env's
flat vector (features, then the style).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np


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

