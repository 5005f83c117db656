"""Reward terms of ``grf_single_player_v3``: v2's, with the approach to the asked shot zone shaped ten times as strongly.

Why (docs/training.md, "Why the shot styles fail from the paper's starts"): the v2 policy of updates
620-650 scores from 4 of 10 starts inside the penalty area when a shot from there is asked, yet from the
paper's starts it carries the ball to x = 0.3-0.5, meets the defender and keeps the ball there for the
rest of the episode: 0 goals from an asked zone in 36 evaluation episodes. The only dense signal toward
the zone is the approach term, and under ``advantage_norm power`` its share of the policy advantage's
variance was 0.01, beside 0.25 for the shot term and 0.23 for the goal bonus.

| term | v2 scale | v3 scale |
|---|---|---|
| approach_goal_area, approach_penalty_area | 1 | ``APPROACH_SCALE`` = 10 |

Every other term is v2's. The approach terms are potential-based (``γ Φ(s') − Φ(s)``, ``Φ = 0`` once the
episode ends; Ng, Harada and Russell, ICML 1999), so a larger scale leaves the best policy as it was
and only makes the way to the zone easier to learn: an episode's approach terms sum to
``−10 Φ(start)`` discounted, whatever the policy does. Carrying the ball from the centre spot into the
penalty area now pays about 3.4 on the way (v2: 0.34), where the first shot from the zone pays
``0.2 + 0.03 · steps left`` (9.2 with 300 steps left). The term names are v2's, so a v3 run can start from a v2 run's
weights (``lcmsp train --init_from``).
"""

from __future__ import annotations

import dataclasses

from envs.football.rewards import RewardTerm
from envs.football.rewards_v2 import TERMS_SINGLE_PLAYER_V2

APPROACH_SCALE = 10.0
"""Scale of the approach terms (v2: 1)."""


def _v3(terms_v2: tuple[RewardTerm, ...]) -> tuple[RewardTerm, ...]:
    return tuple(dataclasses.replace(term, scale=APPROACH_SCALE) if term.name.startswith("approach_") else term
                 for term in terms_v2)


TERMS_SINGLE_PLAYER_V3: tuple[RewardTerm, ...] = _v3(TERMS_SINGLE_PLAYER_V2)
"""``grf_single_player_v3``'s terms: v2's, in v2's order, the approach terms at ``APPROACH_SCALE``."""
