"""GRF 5v5: four outfield agents a side (or team_1 on the built-in AI), 3,000 steps, full rules."""

from envs.football._module import module_functions
from envs.football.scenarios import FIVE_V_FIVE as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
