"""``lcmsp/HighwayStyle-v4``: v3 whose TTC term pays for the headway its style asks for, short as well as long.

v1-v3 pay the TTC term as ``c_ttc · ω_ttc · ttc / H``: at ω_ttc = 0 it pays
nothing, so a low TTC style says "no preference" where its Table 10 criterion
asks for an average TTC under 7.5 s. The v3 policies met that criterion in a
third of the episodes asking for it, at an average TTC of 7.4 s, by what the
other styles happened to do (docs/results.md). v4 pays the TTC term the way
Speed's term pays for speed (``envs.highway.rewards``): the style picks a target
headway and the term pays for being near it,

========  ===========================================================================
term      value per step
========  ===========================================================================
ttc       ``c_ttc · clip(1 − |ttc − ttc*| / H, 0, 1)`` with
          ``ttc* = ttc_low + ω_ttc · (H − ttc_low)``, ``H`` the TTC horizon (10 s)
(others)  v3's
========  ===========================================================================

With ``ttc_low`` = 4 s the targets are 4 / 7 / 10 s at ω_ttc = 0 / 0.5 / 1,
inside the low, mid and high ranges of Table 10 (under 7.5, 6-9, from 8.5 s).
At ω_ttc = 1 the term is v1's exactly (``c_ttc · ttc / H``); it still pays at
most ``c_ttc`` a step, so v1's collision cost still outweighs what a crash could
buy. The observation, simulation, shield, metrics and criteria are v3's, so a v3
policy can start a v4 run (``--init_from``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.highway.metrics import StepMetrics
from envs.highway.style_env_v3 import HighwayStyleConfigV3, HighwayStyleEnvV3
from envs.styles import HIGHWAY


def target_ttc_s(omega: float, low_s: float, horizon_s: float) -> float:
    """``ttc* = ttc_low + ω · (H − ttc_low)``: the headway the TTC style asks for."""
    return low_s + float(omega) * (horizon_s - low_s)


def ttc_term(ttc_s: float, omega: float, coefficient: float, low_s: float, horizon_s: float) -> float:
    """v4's TTC term for one step (module table); ``ttc_s`` is capped at the horizon here."""
    gap = abs(min(float(ttc_s), horizon_s) - target_ttc_s(omega, low_s, horizon_s))
    return coefficient * float(np.clip(1.0 - gap / horizon_s, 0.0, 1.0))


@dataclass(frozen=True)
class HighwayStyleConfigV4(HighwayStyleConfigV3):
    """v3's settings and the headway a TTC style of 0 asks for."""

    ttc_low_s: float = 4.0
    """``ttc_low``: the TTC term's target at ω_ttc = 0 (it rises linearly to the horizon at 1)."""


class HighwayStyleEnvV4(HighwayStyleEnvV3):
    """v3 with the two-sided TTC term (module docstring)."""

    def __init__(self, config: HighwayStyleConfigV4 | None = None, render_mode: str | None = None,
                 **overrides: Any) -> None:
        config = config or HighwayStyleConfigV4()
        if not isinstance(config, HighwayStyleConfigV4):
            raise ValueError("HighwayStyle-v4 needs a HighwayStyleConfigV4 (the TTC term's low target)")
        if not 0.0 <= config.ttc_low_s <= config.ttc_horizon_s:
            raise ValueError(f"ttc_low_s = {config.ttc_low_s} must lie in [0, ttc_horizon_s = {config.ttc_horizon_s}]")
        super().__init__(config, render_mode, **overrides)
        self._ttc_index = HIGHWAY.index("ttc")

    def _reward_terms(self, metrics: StepMetrics) -> dict[str, float]:
        terms = super()._reward_terms(metrics)
        terms["ttc"] = ttc_term(metrics.ttc_s, self._style[self._ttc_index], self.config.rewards.ttc,
                                self.config.ttc_low_s, self.config.ttc_horizon_s)
        return terms
