"""GRF 5v5 v3: grf_5v5_v1 with each teammate's pass lane in its features
(envs.football.features.FeatureEncoder.pass_lanes)."""

from envs.football._module import module_functions
from envs.football.scenarios import FIVE_V_FIVE_V3 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
