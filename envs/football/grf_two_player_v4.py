"""GRF two-player v4: grf_two_player_v3 (the episode memory) with each teammate's pass lane in its features,
open by the two-player teacher's margins (envs.football.features.FeatureEncoder.pass_lanes)."""

from envs.football._module import module_functions
from envs.football.scenarios import TWO_PLAYER_V4 as SCENARIO

env, raw_env, parallel_env = module_functions(SCENARIO)

__all__ = ["SCENARIO", "env", "parallel_env", "raw_env"]
