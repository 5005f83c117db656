"""Lazy, idempotent gymnasium registration (string entry points, no heavy imports)."""

from __future__ import annotations

_GYMNASIUM_IDS: dict[str, dict] = {
    "lcmsp/HighwayStyle-v0": {"entry_point": "envs.highway.style_env:HighwayStyleEnv"},
}


def register_envs() -> None:
    """Register every id in ``_GYMNASIUM_IDS`` that gymnasium does not know yet."""
    import gymnasium

    for env_id, kwargs in _GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, **kwargs)
