"""The Highway multi-style environment, ``lcmsp/HighwayStyle-v0`` (paper section 5.1, appendix A).

highway-env's ``highway-v0`` at the paper's setting (A.1): 4 lanes, 50 other
vehicles, simulation and policy at 10 Hz, 40 s episodes (400 steps), an episode
ends early on a collision. The agent picks one of the 5 discrete meta-actions
(LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER) and observes the Kinematics of the
8 nearest vehicles (ego first), normalised and flattened (A.2), followed by the
episode's style vector. The reward is the sum of the style-weighted terms of
:mod:`envs.highway.rewards` (Table 5).

A style is drawn per episode from a :class:`~envs.styles.StyleGenerator`
seeded from ``reset``'s seed, unless ``reset(options={"style": ...})`` gives one
(a dict of named parameters, missing ones neutral, or a full vector);
:meth:`HighwayStyleEnv.set_style` changes it mid-episode.

By default the simulation runs on :class:`~envs.highway.fast_sim.AcceleratedHighwayEnv`,
which gives the same trajectories as stock highway-env several times faster;
``accelerated=False`` runs stock ``HighwayEnv`` instead.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.highway.fast_sim import AcceleratedHighwayEnv
from envs.highway.metrics import EpisodeMetrics, EpisodeRecorder, StepMetrics, measure_step
from envs.highway.rewards import TERM_NAMES, RewardCoefficients, reward_terms, total_reward
from envs.styles import HIGHWAY, StyleGenerator

# After fast_sim, whose guarded import names the missing extra.
from highway_env.envs.highway_env import HighwayEnv  # noqa: E402

# Per-feature bounds of the normalised, clipped Kinematics features; the raw
# heading [rad] is not normalised by highway-env, so it is unbounded.
_FEATURE_BOUNDS: dict[str, tuple[float, float]] = {
    "presence": (0.0, 1.0),
    "x": (-1.0, 1.0),
    "y": (-1.0, 1.0),
    "vx": (-1.0, 1.0),
    "vy": (-1.0, 1.0),
    "heading": (-np.inf, np.inf),
    "cos_h": (-1.0, 1.0),
    "sin_h": (-1.0, 1.0),
}
# Distinguishes the style generator's stream from the traffic's, which
# gymnasium seeds from the same reset seed.
_STYLE_STREAM = 0x5747


@dataclass(frozen=True)
class HighwayStyleConfig:
    """Settings of :class:`HighwayStyleEnv`; the defaults are the paper's (A.1, A.2)."""

    lanes_count: int = 4
    """Lanes of the highway."""
    vehicles_count: int = 50
    """Other vehicles (highway-env's IDM/MOBIL traffic)."""
    simulation_frequency_hz: int = 10
    """Physics steps per second."""
    policy_frequency_hz: int = 10
    """Agent decisions per second; a multiple of it must equal the simulation frequency."""
    duration_s: float = 40.0
    """Episode length before truncation (400 steps at 10 Hz)."""
    observed_vehicles: int = 8
    """Rows of the Kinematics observation (highway-env's ``vehicles_count``: the ego and the 7 nearest)."""
    features: tuple[str, ...] = ("presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h")
    """Kinematics features per row (A.2: position, velocity, heading, trigonometric heading)."""
    speed_range_mps: tuple[float, float] = (20.0, 30.0)
    """Minimum and maximum speed of the Speed term (the ego's target speeds are 20, 25, 30 m/s)."""
    ttc_horizon_s: float = 10.0
    """Cap of the time to collision, in the reward and the metrics."""
    rewards: RewardCoefficients = field(default_factory=RewardCoefficients)
    """Scale of each reward term."""
    accelerated: bool = True
    """Simulate on the accelerated highway-env (same trajectories) instead of the stock one."""

    def __post_init__(self) -> None:
        if self.lanes_count < 3:
            raise ValueError(f"lanes_count = {self.lanes_count}: the three lane groups need at least 3 lanes")
        if self.vehicles_count < 0:
            raise ValueError(f"vehicles_count = {self.vehicles_count} must be >= 0")
        if self.policy_frequency_hz <= 0 or self.simulation_frequency_hz <= 0:
            raise ValueError("simulation_frequency_hz and policy_frequency_hz must be positive")
        if self.simulation_frequency_hz % self.policy_frequency_hz:
            raise ValueError(
                f"simulation_frequency_hz = {self.simulation_frequency_hz} is not a multiple of "
                f"policy_frequency_hz = {self.policy_frequency_hz}"
            )
        if self.duration_s <= 0:
            raise ValueError(f"duration_s = {self.duration_s} must be positive")
        if self.observed_vehicles < 1:
            raise ValueError(f"observed_vehicles = {self.observed_vehicles} must be >= 1")
        unknown = [name for name in self.features if name not in _FEATURE_BOUNDS]
        if unknown or not self.features:
            raise ValueError(f"unknown Kinematics features {unknown}; choose from {', '.join(_FEATURE_BOUNDS)}")
        low, high = self.speed_range_mps
        if not low < high:
            raise ValueError(f"speed_range_mps = {self.speed_range_mps} must be (low, high) with low < high")
        if self.ttc_horizon_s <= 0:
            raise ValueError(f"ttc_horizon_s = {self.ttc_horizon_s} must be positive")

    def highway_config(self) -> dict[str, Any]:
        """The highway-env configuration of this setting, for ``highway-v0`` or the accelerated env alike."""
        return {
            "observation": {
                "type": "Kinematics",
                "vehicles_count": self.observed_vehicles,
                "features": list(self.features),
            },
            "action": {"type": "DiscreteMetaAction"},
            "lanes_count": self.lanes_count,
            "vehicles_count": self.vehicles_count,
            "simulation_frequency": self.simulation_frequency_hz,
            "policy_frequency": self.policy_frequency_hz,
            "duration": self.duration_s,
        }

    @property
    def kinematics_shape(self) -> tuple[int, int]:
        return self.observed_vehicles, len(self.features)


class HighwayStyleEnv(gym.Env):
    """highway-v0 at the paper's setting with a style vector in the observation and style-weighted rewards.

    Observation: the flattened Kinematics array (``observed_vehicles`` x
    ``features``) followed by the ``HIGHWAY`` style vector, float32. ``info``
    of every step holds the step metrics (``speed_mps``, ``ttc_s``, ``lane``,
    ``lane_group``, ``lane_change_action``, ``lane_changed``, ``crashed``), the
    weighted ``reward_terms`` (their sum is the reward) and the ``style``;
    the last step of an episode also holds ``episode_metrics``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    reward_term_names = TERM_NAMES
    """The names of ``info["reward_terms"]``, in order."""

    def __init__(
        self,
        config: HighwayStyleConfig | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        """``overrides`` replace fields of ``config`` by name, e.g. ``gym.make(id, accelerated=False)``."""
        super().__init__()
        config = config or HighwayStyleConfig()
        unknown = [name for name in overrides if name not in {f.name for f in dataclasses.fields(config)}]
        if unknown:
            raise ValueError(f"unknown HighwayStyleConfig fields {unknown}")
        self.config = dataclasses.replace(config, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.config.policy_frequency_hz}

        sim_class = AcceleratedHighwayEnv if self.config.accelerated else HighwayEnv
        self._sim = sim_class(config=self.config.highway_config(), render_mode=render_mode)
        self.action_space = spaces.Discrete(5)
        low, high = self._observation_bounds()
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float32)

        self._styles = StyleGenerator(HIGHWAY, seed=None)
        self._style = HIGHWAY.neutral()
        self._recorder = EpisodeRecorder(step_s=1.0 / self.config.policy_frequency_hz)
        self._lane = 0

    # ------------------------------------------------------------ gymnasium
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode; ``options={"style": dict_or_vector}`` fixes its style, else one is drawn."""
        options = dict(options or {})
        unknown = sorted(set(options) - {"style"})
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; the only option is 'style'")
        # Check the style before touching the simulation, so a bad one leaves the env as it was.
        style = HIGHWAY.coerce(options["style"]) if "style" in options else None
        super().reset(seed=seed)
        if seed is not None:
            self._styles.seed(int(np.random.SeedSequence([seed, _STYLE_STREAM]).generate_state(1)[0]))
        self._style = style if style is not None else self._styles.sample()
        kinematics, _ = self._sim.reset(seed=seed)
        self._recorder.reset()
        metrics = measure_step(self._sim, None, self._target_lane(), self.config.ttc_horizon_s)
        self._lane = metrics.lane
        self._on_reset(metrics)
        info = {**metrics.as_info(), "style": self._style.copy()}
        return self._observation(kinematics), info

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One decision (0.1 s): terminated on a collision, truncated at the episode's duration."""
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        target_lane_before = self._target_lane()
        kinematics, _, terminated, truncated, _ = self._sim.step(int(action))
        metrics = measure_step(self._sim, int(action), target_lane_before, self.config.ttc_horizon_s, self._lane)
        self._lane = metrics.lane
        self._recorder.record(metrics)
        terms = self._reward_terms(metrics)
        self._on_step(metrics, bool(terminated))
        info: dict[str, Any] = {**metrics.as_info(), "reward_terms": terms, "style": self._style.copy()}
        if terminated or truncated:
            info["episode_metrics"] = self.episode_metrics().as_dict()
        return self._observation(kinematics), total_reward(terms), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        return self._sim.render()

    def close(self) -> None:
        self._sim.close()

    # ----------------------------------------------------------------- style
    def set_style(self, style: Mapping[str, float] | Sequence[float] | np.ndarray) -> None:
        """Switch to another style mid-episode (a new instruction arrived).

        Takes a dict of named parameters (missing ones neutral) or a full
        vector; raises ``ValueError`` naming a bad parameter. The next step's
        reward and observation use the new style.
        """
        self._style = HIGHWAY.coerce(style)

    @property
    def style(self) -> np.ndarray:
        """The current style vector (a copy)."""
        return self._style.copy()

    # ------------------------------------------------------------- metrics
    def episode_metrics(self, since: int = 0) -> EpisodeMetrics:
        """Table 3 / Table 10 indicators of the steps taken since the last reset (from step ``since`` on)."""
        return self._recorder.summary(since)

    @property
    def sim(self) -> HighwayEnv:
        """The highway-env simulation underneath (road, vehicles), for inspection and tests."""
        return self._sim

    # -------------------------------------------------------------- private
    def _observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        rows, _ = self.config.kinematics_shape
        low = np.array([_FEATURE_BOUNDS[name][0] for name in self.config.features] * rows, dtype=np.float32)
        high = np.array([_FEATURE_BOUNDS[name][1] for name in self.config.features] * rows, dtype=np.float32)
        style_low = np.zeros(HIGHWAY.dim, dtype=np.float32)
        style_high = np.ones(HIGHWAY.dim, dtype=np.float32)
        return np.concatenate([low, style_low]), np.concatenate([high, style_high])

    def _observation(self, kinematics: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(kinematics, dtype=np.float32).reshape(-1), self._style])

    def _on_reset(self, metrics: StepMetrics) -> None:
        """Hook for subclasses: the episode started in the state ``metrics`` describes."""

    def _on_step(self, metrics: StepMetrics, terminated: bool) -> None:
        """Hook for subclasses: called after a step's reward terms were computed."""

    def _target_lane(self) -> int:
        return int(self._sim.vehicle.target_lane_index[2])

    def _reward_terms(self, metrics: StepMetrics) -> dict[str, float]:
        return reward_terms(
            self._style,
            speed_mps=metrics.speed_mps,
            ttc_s=metrics.ttc_s,
            lane_group_name=metrics.lane_group,
            lane_changed=metrics.lane_changed,
            crashed=metrics.crashed,
            coefficients=self.config.rewards,
            speed_range_mps=self.config.speed_range_mps,
            ttc_horizon_s=self.config.ttc_horizon_s,
        )
