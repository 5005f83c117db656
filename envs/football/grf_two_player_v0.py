"""GRF two-player: two agents and their goalkeeper against two AI players and a keeper, random starts, 400 steps."""

from envs.football._module import module_functions
from envs.football.scenarios import TWO_PLAYER as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
