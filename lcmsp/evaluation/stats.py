"""Summary statistics shared by the evaluation tables."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

# Table 2's row order; anything else (abstract) after them.
TYPE_ORDER: tuple[str, ...] = ("normal", "long", "short", "inference", "unseen")


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1); the std of a single value is reported as 0.

    Raises on an empty sequence: a table cell with no data is a bug upstream.
    """
    data = np.asarray(list(values), dtype=np.float64)
    if data.size == 0:
        raise ValueError("no values to summarise")
    return float(data.mean()), float(data.std(ddof=1)) if data.size > 1 else 0.0


def ordered_types(types: Iterable[str]) -> list[str]:
    """Distinct instruction types in Table 2's order."""
    present = set(types)
    return [t for t in TYPE_ORDER if t in present] + sorted(present - set(TYPE_ORDER))


def over_seeds(values_by_seed: dict[int, list[float]]) -> tuple[float, float, int]:
    """Mean of each seed's values, then mean and std of those means over seeds, and the number of seeds."""
    means = [float(np.mean(values)) for _, values in sorted(values_by_seed.items()) if values]
    mean, std = mean_std(means)
    return mean, std, len(means)
