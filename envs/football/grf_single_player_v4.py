"""GRF single-player v4: grf_single_player_v1 with the episode memory in its features
(envs.football.metrics.memory_values)."""

from envs.football._module import module_functions
from envs.football.scenarios import SINGLE_PLAYER_V4 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
