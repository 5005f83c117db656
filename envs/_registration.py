"""Lazy, idempotent gymnasium registration (string entry points, no heavy imports)."""

from __future__ import annotations

_FOOTBALL_TEAM_ENV = "envs.football.single_agent:FootballTeamEnv"

_GYMNASIUM_IDS: dict[str, dict] = {
    "lcmsp/HighwayStyle-v0": {"entry_point": "envs.highway.style_env:HighwayStyleEnv"},
    "lcmsp/HighwayStyle-v1": {"entry_point": "envs.highway.style_env_v1:HighwayStyleEnvV1"},
    "lcmsp/HighwayStyle-v2": {"entry_point": "envs.highway.style_env_v2:HighwayStyleEnvV2"},
    "lcmsp/HighwayStyle-v3": {"entry_point": "envs.highway.style_env_v3:HighwayStyleEnvV3"},
    "lcmsp/HighwayStyle-v4": {"entry_point": "envs.highway.style_env_v4:HighwayStyleEnvV4"},
    "lcmsp/HighwayStyle-v5": {"entry_point": "envs.highway.style_env_v5:HighwayStyleEnvV5"},
    # Single-agent views of the football scenarios: one agent controls team_0 (envs/football/single_agent.py).
    "lcmsp/GRFSinglePlayer-v0": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_single_player_v0"}},
    "lcmsp/GRFTwoPlayer-v0": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_two_player_v0"}},
    "lcmsp/GRFSinglePlayer-v1": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_single_player_v1"}},
    "lcmsp/GRFTwoPlayer-v1": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_two_player_v1"}},
    "lcmsp/GRFSinglePlayer-v2": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_single_player_v2"}},
    "lcmsp/GRFSinglePlayer-v3": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_single_player_v3"}},
    "lcmsp/GRFSinglePlayer-v4": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_single_player_v4"}},
    "lcmsp/GRFTwoPlayer-v2": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_two_player_v2"}},
    "lcmsp/GRFTwoPlayer-v3": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_two_player_v3"}},
    "lcmsp/GRFTwoPlayer-v4": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_two_player_v4"}},
    "lcmsp/GRF5v5-v0": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_5v5_v0"}},
    "lcmsp/GRF5v5-v1": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_5v5_v1"}},
    "lcmsp/GRF5v5-v2": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_5v5_v2"}},
    "lcmsp/GRF5v5-v3": {"entry_point": _FOOTBALL_TEAM_ENV, "kwargs": {"scenario": "grf_5v5_v3"}},
}


def register_envs() -> None:
    """Register every id in ``_GYMNASIUM_IDS`` that gymnasium does not know yet."""
    import gymnasium

    for env_id, kwargs in _GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, **kwargs)
