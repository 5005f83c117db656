"""The Highway scenario: highway-env's ``highway-v0`` as a multi-style environment.

* :mod:`envs.highway.style_env` - :class:`HighwayStyleEnv`, registered as ``lcmsp/HighwayStyle-v0``;
* :mod:`envs.highway.rewards` - the style-weighted reward terms (paper Table 5);
* :mod:`envs.highway.metrics` - step and episode metrics, success criteria (Tables 3 and 10);
* :mod:`envs.highway.fast_sim` - the accelerated highway-env simulation (same trajectories as stock).

Importing this package imports highway-env (the ``highway`` extra).
"""

from envs.highway.metrics import (
    SUCCESS_THRESHOLDS,
    EpisodeMetrics,
    StepMetrics,
    evaluate_success,
    instruction_succeeded,
)
from envs.highway.rewards import RewardCoefficients
from envs.highway.style_env import HighwayStyleConfig, HighwayStyleEnv

__all__ = [
    "SUCCESS_THRESHOLDS",
    "EpisodeMetrics",
    "HighwayStyleConfig",
    "HighwayStyleEnv",
    "RewardCoefficients",
    "StepMetrics",
    "evaluate_success",
    "instruction_succeeded",
]
