"""``lcmsp/HighwayStyle-v1``: the highway scenario with rewards that make every style pay (docs/highway.md).

The same simulation, actions, metrics and style vector as
:class:`~envs.highway.style_env.HighwayStyleEnv` (v0, kept for the policies
trained on it); the reward terms are those of :mod:`envs.highway.rewards_v1`,
and the observation has two more features before the style vector: the share
of the episode left and the time since the ego's last completed lane change
(divided by the episode's duration, 1 before the first), which those terms
depend on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs.highway.metrics import StepMetrics
from envs.highway.rewards_v1 import TERMS, RewardCoefficientsV1, lane_potential, reward_terms_v1
from envs.highway.style_env import HighwayStyleConfig, HighwayStyleEnv
from envs.styles import HIGHWAY

TIME_FEATURES: tuple[str, ...] = ("episode_left", "since_lane_change")
"""The features v1 adds after the Kinematics rows, in order."""


@dataclass(frozen=True)
class HighwayStyleConfigV1(HighwayStyleConfig):
    """v0's settings with the v1 reward scales."""

    rewards: RewardCoefficientsV1 = field(default_factory=RewardCoefficientsV1)  # type: ignore[assignment]
    """Scale of each v1 reward term."""


class HighwayStyleEnvV1(HighwayStyleEnv):
    """v0 with the v1 reward terms and the two time features (module docstring)."""

    reward_term_names = TERMS

    def __init__(self, config: HighwayStyleConfigV1 | None = None, render_mode: str | None = None,
                 **overrides: Any) -> None:
        config = config or HighwayStyleConfigV1()
        if not isinstance(config.rewards, RewardCoefficientsV1):
            raise ValueError("HighwayStyle-v1 needs RewardCoefficientsV1 rewards; v0's coefficients are for v0")
        super().__init__(config, render_mode, **overrides)
        self._episode_steps = int(round(self.config.duration_s * self.config.policy_frequency_hz))
        self._step_s = 1.0 / self.config.policy_frequency_hz
        self._steps_taken = 0
        self._since_change_s = self.config.duration_s
        self._potential = 0.0

    # -------------------------------------------------------------- hooks
    def _on_reset(self, metrics: StepMetrics) -> None:
        self._steps_taken = 0
        self._since_change_s = self.config.duration_s
        self._potential = self._lane_potential()

    def _on_step(self, metrics: StepMetrics, terminated: bool) -> None:
        self._since_change_s = 0.0 if metrics.lane_change_completed else self._since_change_s + self._step_s

    def _reward_terms(self, metrics: StepMetrics) -> dict[str, float]:
        self._steps_taken += 1
        since = self._since_change_s + self._step_s
        potential_after = 0.0 if metrics.crashed else self._lane_potential()
        terms = reward_terms_v1(
            self._style,
            speed_mps=metrics.speed_mps,
            ttc_s=metrics.ttc_s,
            lane_group_name=metrics.lane_group,
            lane_change_completed=metrics.lane_change_completed,
            since_change_s=since,
            crashed=metrics.crashed,
            steps_left=max(self._episode_steps - self._steps_taken, 0),
            potential_before=self._potential,
            potential_after=potential_after,
            coefficients=self.config.rewards,
            speed_range_mps=self.config.speed_range_mps,
            ttc_horizon_s=self.config.ttc_horizon_s,
            episode_s=self.config.duration_s,
        )
        self._potential = potential_after
        return terms

    # ------------------------------------------------------------ private
    def _lane_position(self) -> float:
        """The ego's lane id plus its lateral offset from that lane's centre, in lane widths."""
        ego = self._sim.vehicle
        lane = self._sim.road.network.get_lane(ego.lane_index)
        longitudinal, lateral = lane.local_coordinates(ego.position)
        return float(ego.lane_index[2]) + float(lateral) / float(lane.width_at(longitudinal))

    def _lane_potential(self) -> float:
        lanes = self.config.lanes_count
        position = float(np.clip(self._lane_position(), 0.0, lanes - 1))
        return lane_potential(self._style, position, lanes, self.config.rewards.lane_shaping)

    def _observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = super()._observation_bounds()
        split = low.size - HIGHWAY.dim  # the style vector stays last
        extra_low, extra_high = np.zeros(len(TIME_FEATURES), np.float32), np.ones(len(TIME_FEATURES), np.float32)
        return (np.concatenate([low[:split], extra_low, low[split:]]),
                np.concatenate([high[:split], extra_high, high[split:]]))

    def _observation(self, kinematics: np.ndarray) -> np.ndarray:
        time = np.array([
            max(self._episode_steps - self._steps_taken, 0) / self._episode_steps,
            min(self._since_change_s, self.config.duration_s) / self.config.duration_s,
        ], dtype=np.float32)
        return np.concatenate([np.asarray(kinematics, dtype=np.float32).reshape(-1), time, self._style])
