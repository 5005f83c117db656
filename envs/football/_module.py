"""Builds the PettingZoo-style module functions (``env``, ``raw_env``, ``parallel_env``) of a scenario."""

from __future__ import annotations

from typing import Callable

from envs.football.parallel_env import FootballStyleEnv
from envs.football.scenarios import FootballScenario


def module_functions(scenario: FootballScenario) -> tuple[Callable, Callable, Callable]:
    def parallel_env(**kwargs) -> FootballStyleEnv:
        return FootballStyleEnv(scenario, **kwargs)

    def raw_env(**kwargs):
        """The AEC (turn-by-turn) form, for AEC-only tools."""
        from pettingzoo.utils.conversions import parallel_to_aec

        return parallel_to_aec(parallel_env(**kwargs))

    def env(**kwargs):
        """The AEC form with PettingZoo's order enforcing wrapper."""
        from pettingzoo.utils import wrappers

        return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))

    parallel_env.__doc__ = f"The {scenario.name} scenario as a PettingZoo ParallelEnv (see FootballStyleEnv)."
    return env, raw_env, parallel_env
