"""GRF single-player v1: grf_single_player_v0 with the reward terms of envs.football.rewards_v1."""

from envs.football._module import module_functions
from envs.football.scenarios import SINGLE_PLAYER_V1 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
