"""GRF single-player v2: grf_single_player_v1 with the reward terms of envs.football.rewards_v2."""

from envs.football._module import module_functions
from envs.football.scenarios import SINGLE_PLAYER_V2 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
