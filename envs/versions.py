"""The versions of each scenario's env, by the scenario's CLI name.

An env's behaviour change (rewards, observation) gets a new version; the old
one stays, for the policies trained on it. A checkpoint records the version
it was trained on (``env_version`` in its meta; absent means 0), and
evaluation builds that version.
"""

from __future__ import annotations

ENV_VERSIONS: dict[str, tuple[int, ...]] = {
    "highway": (0, 1),
    "grf-single-player": (0, 1),
    "grf-two-player": (0, 1),
    "grf-5v5": (0,),
}
"""Scenario -> the env versions that exist."""

HIGHWAY_IDS: dict[int, str] = {0: "lcmsp/HighwayStyle-v0", 1: "lcmsp/HighwayStyle-v1"}
"""Highway env version -> its gymnasium id."""

FOOTBALL_MODULES: dict[str, str] = {
    "grf-single-player": "envs.football.grf_single_player_v{}",
    "grf-two-player": "envs.football.grf_two_player_v{}",
    "grf-5v5": "envs.football.grf_5v5_v{}",
}
"""Football scenario -> its PettingZoo module, with ``{}`` for the version."""


def env_versions(scenario: str) -> tuple[int, ...]:
    """The env versions of ``scenario``; a ValueError names the known scenarios."""
    try:
        return ENV_VERSIONS[scenario]
    except KeyError:
        raise ValueError(f"unknown scenario {scenario!r}; choose one of {', '.join(ENV_VERSIONS)}") from None


def check_version(scenario: str, version: int) -> int:
    """``version`` if ``scenario`` has it, else a ValueError naming the versions it has."""
    if int(version) not in env_versions(scenario):
        raise ValueError(f"{scenario} has no env version {version}; it has "
                         f"{', '.join(f'v{v}' for v in env_versions(scenario))}")
    return int(version)


def football_module_name(scenario: str, version: int = 0) -> str:
    """The PettingZoo module of a football scenario's env version."""
    check_version(scenario, version)
    return FOOTBALL_MODULES[scenario].format(int(version))


def make_highway_env(version: int = 0, **kwargs):
    """The highway env of ``version`` (kwargs go to its constructor, e.g. ``render_mode``)."""
    check_version("highway", version)
    if int(version) == 1:
        from envs.highway.style_env_v1 import HighwayStyleEnvV1

        return HighwayStyleEnvV1(**kwargs)
    from envs.highway.style_env import HighwayStyleEnv

    return HighwayStyleEnv(**kwargs)
