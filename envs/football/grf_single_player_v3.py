"""GRF single-player v3: grf_single_player_v2 with the reward terms of envs.football.rewards_v3."""

from envs.football._module import module_functions
from envs.football.scenarios import SINGLE_PLAYER_V3 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
