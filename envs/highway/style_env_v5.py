"""``lcmsp/HighwayStyle-v5``: v4 whose safety shield also steers away from a car it cannot brake behind.

The ego's slowest target speed is 20 m/s and some of the traffic drives slower
(17-20 m/s). v3's and v4's shield brakes inside its margins, which cannot stop
the ego closing on such a car: it follows it pressing SLOWER until it hits it.
All 4 crashes of the shipped v4 policy in 48 drives at Speed 1 (2026-12-22;
docs/highway.md, "v5") were of that kind, and in 2 of them a neighbouring lane
was open all along. v5's shield (:mod:`envs.highway.shield`, ``steer``) changes
into the neighbouring lane that clears its lane-change margins once such a car
is within 15 m or 4 s; the change counts as an override (``shield`` term,
``info["shielded"]``) like every other. It removes that crash and not the
risk: on the same drives the v4 policy crashed as often on v5 (4 of 48), the
ego meeting such cars with both neighbouring lanes taken
(``benchmarks/highway_crashes.py``).

Everything else (observation, simulation, reward terms and their names, metrics,
criteria) is v4's, so a v4 policy plays v5 and starts a v5 run (``--init_from``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from envs.highway.shield import ShieldSettings
from envs.highway.style_env_v4 import HighwayStyleConfigV4, HighwayStyleEnvV4


@dataclass(frozen=True)
class HighwayStyleConfigV5(HighwayStyleConfigV4):
    """v4's settings with the steering shield."""

    shield: ShieldSettings = field(default_factory=lambda: ShieldSettings(steer=True))
    """The shield's margins; v5's steers."""


class HighwayStyleEnvV5(HighwayStyleEnvV4):
    """v4 behind the steering shield (module docstring)."""

    def __init__(self, config: HighwayStyleConfigV5 | None = None, render_mode: str | None = None,
                 **overrides: Any) -> None:
        config = config or HighwayStyleConfigV5()
        if not isinstance(config, HighwayStyleConfigV5):
            raise ValueError("HighwayStyle-v5 needs a HighwayStyleConfigV5 (the steering shield's settings)")
        super().__init__(config, render_mode, **overrides)
