"""The football scenarios by name, for codebases that build envs from a string.

``parallel_env(name, **kwargs)`` and ``aec_env(name, **kwargs)`` are the
PettingZoo creators of every scenario in :data:`FOOTBALL_ENVS` (the same as
``envs.football.<name>.parallel_env`` / ``.env``). Nothing is imported until an
env is made.

Vector-env libraries (SuperSuit's ``pettingzoo_env_to_vec_env_v1``, RLlib's
default models) need one ``Box`` per agent, so :class:`FlatObservationEnv`
concatenates each agent's dict observation as ``[observation | style |
action_mask]`` (float32). The mask is the last ``action_space(agent).n``
values, exactly 0.0 or 1.0; :meth:`FlatObservationEnv.split` gives the dict
back. ``flat_parallel_env(name, **kwargs)`` builds one. Like the plain env, it
pickles as its recipe (a copy is a fresh env built from the same arguments),
which is what SuperSuit's ``concat_vec_envs_v1`` does with its argument.

Array-based collectors (TorchRL's ``PettingZooWrapper``) need infos with the
same keys and shapes at every reset and step: :class:`ArrayInfoEnv` gives
``{"reward_terms": float32 vector in env.rewards.names order, "replaced_action":
the illegal action replaced by idle, or -1}``; :func:`torchrl_env` builds the
TorchRL env on it. The string and end-of-episode infos stay on the inner env
(``team_stats``, ``team_side``).
"""

from __future__ import annotations

import functools
import importlib
from types import ModuleType
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

def _football_envs() -> tuple[str, ...]:
    """The PettingZoo module names of every version of the registered football scenarios."""
    from envs.scenarios import scenarios

    names = []
    for scenario in scenarios():
        pattern = getattr(scenario.env_factory, "module_pattern", None)  # the built-in GRF scenarios' factory
        if pattern is not None:
            names += [pattern.format(version).rsplit(".", 1)[1] for version in scenario.versions]
    return tuple(names)


FOOTBALL_ENVS: tuple[str, ...] = _football_envs()
"""``grf_single_player_v0``, ``grf_single_player_v1``, ... (from ``envs.scenarios``)."""
# The order of the flat observation; the mask comes last so a model can slice it off the end.
FLAT_KEYS: tuple[str, ...] = ("observation", "style", "action_mask")


def football_module(name: str) -> ModuleType:
    """The PettingZoo module of a football scenario (``env``, ``raw_env``, ``parallel_env``, ``SCENARIO``)."""
    if name not in FOOTBALL_ENVS:
        raise ValueError(f"unknown football env {name!r}; known: {', '.join(FOOTBALL_ENVS)}")
    return importlib.import_module(f"envs.football.{name}")


def parallel_env(name: str, **kwargs: Any) -> ParallelEnv:
    """The scenario ``name`` as a PettingZoo ``ParallelEnv``; ``kwargs`` go to ``FootballStyleEnv``."""
    return football_module(name).parallel_env(**kwargs)


def aec_env(name: str, **kwargs: Any) -> AECEnv:
    """The scenario ``name`` as a PettingZoo AEC env (with the order enforcing wrapper)."""
    return football_module(name).env(**kwargs)


def flat_parallel_env(name: str, **kwargs: Any) -> FlatObservationEnv:
    """The scenario ``name`` with flat ``Box`` observations (see the module docstring)."""
    return FlatObservationEnv(parallel_env(name, **kwargs))


def torchrl_env(name: str, seed: int | None = None, return_state: bool = True, device: Any = "cpu", **kwargs: Any):
    """The scenario ``name`` as a TorchRL ``PettingZooWrapper`` (one group of agents, masks in ``action_mask``)."""
    try:
        from torchrl.envs import PettingZooWrapper
    except ImportError as error:
        raise ImportError("torchrl is not installed: pip install -e '.[ray]'") from error
    return PettingZooWrapper(env=ArrayInfoEnv(parallel_env(name, **kwargs)), return_state=return_state,
                             categorical_actions=True, seed=seed, device=device)


class ArrayInfoEnv(BaseParallelWrapper):
    """Infos of fixed keys and shapes (see the module docstring), for collectors that stack them into arrays."""

    def __init__(self, env: ParallelEnv) -> None:
        super().__init__(env)
        self._term_names = tuple(env.unwrapped.rewards.names)

    @property
    def reward_term_names(self) -> tuple[str, ...]:
        """The order of ``infos[agent]["reward_terms"]``."""
        return self._term_names

    def reset(self, seed: int | None = None, options: dict | None = None):
        observations, infos = self.env.reset(seed=seed, options=options)
        return observations, {agent: self._array_info({}) for agent in infos}

    def step(self, actions):
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return (observations, rewards, terminations, truncations,
                {agent: self._array_info(info) for agent, info in infos.items()})

    def _array_info(self, info: dict[str, Any]) -> dict[str, np.ndarray]:
        terms = info.get("reward_terms", {})
        return {
            "reward_terms": np.array([terms.get(name, 0.0) for name in self._term_names], dtype=np.float32),
            "replaced_action": np.int64(info.get("replaced_action", -1)),
        }


class FlatObservationEnv(BaseParallelWrapper):
    """Each agent's ``{"observation", "action_mask", "style"}`` as one float32 vector, in ``FLAT_KEYS`` order."""

    def __init__(self, env: ParallelEnv) -> None:
        super().__init__(env)
        first = env.possible_agents[0]
        inner = env.observation_space(first)
        if not isinstance(inner, spaces.Dict) or set(inner.spaces) != set(FLAT_KEYS):
            raise ValueError(f"FlatObservationEnv needs dict observations with keys {FLAT_KEYS}, got {inner}")
        if any(env.observation_space(agent) != inner for agent in env.possible_agents):
            raise ValueError("FlatObservationEnv needs every agent to have the same observation space")
        self._sizes = [int(np.prod(inner[key].shape)) for key in FLAT_KEYS]
        self._bounds = np.cumsum([0] + self._sizes)
        low = np.concatenate([np.broadcast_to(inner[key].low, inner[key].shape).ravel() for key in FLAT_KEYS])
        high = np.concatenate([np.broadcast_to(inner[key].high, inner[key].shape).ravel() for key in FLAT_KEYS])
        self._inner_space = inner
        self._flat_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def __reduce__(self):
        # A copy wraps a copy of the inner env (the football env pickles as its recipe).
        return (type(self), (self.env,))

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Box:
        self.env.observation_space(agent)  # raises on an unknown agent
        return self._flat_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        observations, infos = self.env.reset(seed=seed, options=options)
        return self._flatten_all(observations), infos

    def step(self, actions):
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return self._flatten_all(observations), rewards, terminations, truncations, infos

    def flatten(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """One agent's dict observation as its flat vector."""
        return np.concatenate([np.asarray(observation[key], dtype=np.float32).ravel() for key in FLAT_KEYS])

    def split(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """A flat vector (or a batch of them, last axis flat) back as the dict, with the inner dtypes."""
        flat = np.asarray(flat)
        batch = flat.shape[:-1]
        return {key: flat[..., self._bounds[i]:self._bounds[i + 1]]
                .reshape(batch + self._inner_space[key].shape).astype(self._inner_space[key].dtype)
                for i, key in enumerate(FLAT_KEYS)}

    def _flatten_all(self, observations: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        return {agent: self.flatten(observation) for agent, observation in observations.items()}
