"""Pitch geometry in gfootball coordinates, from the attacking team's view.

gfootball's pitch spans x in [-1, 1] (goal line to goal line, 105 m, so
52.5 m per unit) and y in [-0.42, 0.42] (touchline to touchline, 68 m, so
about 81 m per unit); its goal posts stand at y = +-0.044 (7.32 m apart). The
boxes below carry the laws-of-the-game sizes over to those scales.

A team attacks towards x = +1 in its own view; "left" is negative y (the top
of gfootball's screen when facing +x).
"""

from __future__ import annotations

import numpy as np

X_PER_M = 1.0 / 52.5
Y_PER_M = 0.42 / 34.0

GOAL_HALF_WIDTH = 0.044
PENALTY_AREA_X = 1.0 - 16.5 * X_PER_M  # 0.686
PENALTY_AREA_HALF_WIDTH = 20.16 * Y_PER_M  # 0.249
GOAL_AREA_X = 1.0 - 5.5 * X_PER_M  # 0.895
GOAL_AREA_HALF_WIDTH = 9.16 * Y_PER_M  # 0.113

# Thirds of the length (Area X, formation) and channels of the width (Area Y).
#
# Boundary rule, one for the area and formation reward terms and the Table 10
# success criteria: inside the pitch the ranges meet without gaps or overlaps,
# each inner boundary belonging to the range on its +x (+y) side: back
# [-1, -1/3), middle [-1/3, 1/3), front [1/3, 1]; left [-0.42, -0.14), centre
# [-0.14, 0.14), right [0.14, 0.42]. A position off the pitch lies in no range.
# The active-area features use the same inner boundaries (``third_index``,
# ``channel_index``) and, being a one-hot, put an off-pitch position in the
# outer range beside it.
THIRD_X = 1.0 / 3.0
CHANNEL_Y = 0.42 / 3.0

AREA_X = ("back", "middle", "front")
AREA_Y = ("left", "centre", "right")


def in_goal_area(x: float, y: float) -> bool:
    """Inside the opponent's goal area (the six-yard box)."""
    return x >= GOAL_AREA_X and abs(y) <= GOAL_AREA_HALF_WIDTH


def in_penalty_area(x: float, y: float) -> bool:
    """Inside the opponent's penalty area (the goal area included)."""
    return x >= PENALTY_AREA_X and abs(y) <= PENALTY_AREA_HALF_WIDTH


def shot_zone(x: float, y: float) -> str | None:
    """Where a shot from (x, y) counts: ``"goal_area"``, ``"penalty_area"`` (outside the goal area) or None."""
    if in_goal_area(x, y):
        return "goal_area"
    if in_penalty_area(x, y):
        return "penalty_area"
    return None


def third_index(x: np.ndarray | float) -> np.ndarray:
    """0 back, 1 middle, 2 front third (a boundary belongs to the third in front of it, see above)."""
    return (np.asarray(x) >= -THIRD_X).astype(np.int64) + (np.asarray(x) >= THIRD_X)


def channel_index(y: np.ndarray | float) -> np.ndarray:
    """0 left, 1 centre, 2 right channel (a boundary belongs to the channel to its right, see above)."""
    return (np.asarray(y) >= -CHANNEL_Y).astype(np.int64) + (np.asarray(y) >= CHANNEL_Y)


def area_x(x: float) -> str | None:
    """The third of the length that ``x`` lies in (``"back"``, ``"middle"``, ``"front"``), None off the pitch."""
    if not -1.0 <= x <= 1.0:
        return None
    return "back" if x < -THIRD_X else "middle" if x < THIRD_X else "front"


def area_y(y: float) -> str | None:
    """The channel of the width that ``y`` lies in (``"left"``, ``"centre"``, ``"right"``), None off the pitch."""
    if not -0.42 <= y <= 0.42:
        return None
    return "left" if y < -CHANNEL_Y else "centre" if y < CHANNEL_Y else "right"
