"""GRF 5v5 v1: grf_5v5_v0 with the reward terms of envs.football.rewards_v1.TERMS_5V5_V1."""

from envs.football._module import module_functions
from envs.football.scenarios import FIVE_V_FIVE_V1 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
