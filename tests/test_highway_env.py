"""lcmsp/HighwayStyle-v0: gymnasium API, equality with stock highway-env, reward terms, styles.

Everything runs on the real highway-env simulator. Controlled situations are
built by replacing the traffic after a reset with hand-placed vehicles.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import highway_env  # noqa: E402,F401  (registers stock highway-v0; a required dependency: no skip)
from gymnasium.utils.env_checker import check_env  # noqa: E402
from highway_env.envs.common.observation import KinematicObservation  # noqa: E402
from highway_env.road.road import Road  # noqa: E402
from highway_env.vehicle.behavior import IDMVehicle  # noqa: E402

import envs  # noqa: E402,F401  (registers lcmsp/HighwayStyle-v0)
from envs.highway import HighwayStyleConfig, HighwayStyleEnv  # noqa: E402
from envs.highway.fast_sim import (  # noqa: E402
    AcceleratedHighwayEnv,
    FastKinematicObservation,
    IndexedRoad,
    NeighbourIndex,
    collision_candidates,
)
from envs.highway.metrics import (  # noqa: E402
    EpisodeMetrics,
    evaluate_success,
    instruction_succeeded,
    measure_step,
    time_to_collision_s,
)
from envs.highway.rewards import reward_terms, total_reward  # noqa: E402
from envs.styles import HIGHWAY  # noqa: E402

LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)
KINEMATICS = 8 * 8  # observed vehicles x features, before the style vector


def _vehicle_states(road: Road) -> np.ndarray:
    return np.array([[*v.position, v.heading, v.speed, float(v.crashed)] for v in road.vehicles])


def _scene(env: HighwayStyleEnv, ego_lane: int, ego_speed: float, others=(), x0: float = 200.0):
    """Replace the traffic by the ego on ``ego_lane`` and IDM cars given as (lane, dx [m], speed)."""
    sim = env.sim
    road = sim.road
    lane = road.network.get_lane(("0", "1", ego_lane))
    ego = sim.action_type.vehicle_class(road, lane.position(x0, 0), lane.heading_at(x0), ego_speed)
    vehicles = [ego]
    for lane_id, dx, speed in others:
        other_lane = road.network.get_lane(("0", "1", lane_id))
        vehicles.append(IDMVehicle(road, other_lane.position(x0 + dx, 0), other_lane.heading_at(x0 + dx), speed))
    road.vehicles = vehicles
    sim.controlled_vehicles = [ego]
    return ego


def _make(style=None, **overrides) -> HighwayStyleEnv:
    env = HighwayStyleEnv(**overrides)
    env.reset(seed=0, options={"style": style} if style is not None else None)
    return env


# --------------------------------------------------------------- gymnasium API
def test_registered_env_passes_check_env():
    env = gym.make("lcmsp/HighwayStyle-v0")
    assert env.observation_space.shape == (KINEMATICS + HIGHWAY.dim,)
    assert env.action_space == gym.spaces.Discrete(5)
    with pytest.warns(UserWarning):  # the raw heading feature is unbounded, which check_env flags
        check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert {"speed_mps", "ttc_s", "lane", "lane_group", "style"} <= set(info)
    env.close()


def test_renders_the_same_frames_as_stock():
    env = gym.make("lcmsp/HighwayStyle-v0", render_mode="rgb_array")
    stock = gym.make("highway-v0", config=HighwayStyleConfig().highway_config(), render_mode="rgb_array")
    for e in (env, stock):
        e.reset(seed=0)
        e.step(IDLE)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert np.array_equal(frame, stock.render())
    env.close()
    stock.close()


def test_paper_setting():
    env = _make()
    sim = env.sim
    assert sim.config["lanes_count"] == 4 and sim.config["vehicles_count"] == 50
    assert sim.config["simulation_frequency"] == 10 and sim.config["policy_frequency"] == 10
    assert len(sim.road.vehicles) == 51
    assert isinstance(sim.road, IndexedRoad) and isinstance(sim.observation_type, FastKinematicObservation)
    stock = HighwayStyleEnv(accelerated=False).sim
    assert type(stock.road) is Road and type(stock.observation_type) is KinematicObservation
    # 40 s at 10 Hz: truncated after exactly 400 steps when nothing crashes.
    short = _make()
    _scene(short, ego_lane=1, ego_speed=25.0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = short.step(IDLE)
        assert not terminated
        steps += 1
    assert steps == 400


# ----------------------------------------------------------- equality with stock
def _cautious_driver(sim, rng: np.random.Generator) -> int:
    """Mostly IDLE; brakes when the gap ahead closes, changes lanes only into a free gap."""
    ego = sim.vehicle
    ttc = time_to_collision_s(sim.road, ego, 10.0)
    if ttc < 5.0:
        return SLOWER
    action = int(rng.choice([IDLE] * 16 + [LANE_LEFT, LANE_RIGHT, FASTER, SLOWER]))
    if action == FASTER and ttc < 10.0:
        return IDLE
    if action in (LANE_LEFT, LANE_RIGHT):
        lane = ego.lane_index[2] + (-1 if action == LANE_LEFT else 1)
        if any(v is not ego and v.lane_index[2] == lane and abs(v.position[0] - ego.position[0]) < 40
               for v in sim.road.vehicles):
            return IDLE
    return action


def _random_driver(sim, rng: np.random.Generator) -> int:
    return int(rng.integers(0, 5))


def _lockstep(seed: int, driver) -> tuple[int, bool, bool, int]:
    """Run stock highway-v0 and our env with the same seed and actions; assert they agree at every step.

    ``driver`` picks each action from the stock simulation; both envs get it.
    Returns the steps taken, the final terminated and truncated flags and the
    number of lane changes.
    """
    rng = np.random.default_rng(seed)
    config = HighwayStyleConfig()
    stock = gym.make("highway-v0", config=config.highway_config()).unwrapped
    ours = HighwayStyleEnv(config)
    style = {"speed": 0.8, "ttc": 0.3, "change_lane": 1.0, "lane_middle": 1.0}
    stock_obs, _ = stock.reset(seed=seed)
    obs, _ = ours.reset(seed=seed, options={"style": style})
    assert np.array_equal(obs[:KINEMATICS], stock_obs.reshape(-1))
    assert np.array_equal(_vehicle_states(stock.road), _vehicle_states(ours.sim.road))
    steps, terminated, truncated, lane_changes = 0, False, False, 0
    while not (terminated or truncated):
        action = driver(stock, rng)
        target_before = int(stock.vehicle.target_lane_index[2])
        stock_obs, stock_reward, stock_terminated, stock_truncated, _ = stock.step(action)
        obs, reward, terminated, truncated, info = ours.step(action)
        steps += 1
        # Whole traffic, ego included, bit for bit; the observation exactly.
        assert np.array_equal(_vehicle_states(stock.road), _vehicle_states(ours.sim.road)), f"step {steps}"
        assert np.array_equal(obs[:KINEMATICS], stock_obs.reshape(-1)), f"step {steps}"
        assert (terminated, truncated) == (stock_terminated, stock_truncated), f"step {steps}"
        # highway-v0's own reward on our simulation, and our style reward on stock's.
        assert ours.sim._reward(action) == stock_reward
        stock_metrics = measure_step(stock, action, target_before, config.ttc_horizon_s)
        expected = reward_terms(
            HIGHWAY.coerce(style),
            speed_mps=stock_metrics.speed_mps,
            ttc_s=stock_metrics.ttc_s,
            lane_group_name=stock_metrics.lane_group,
            lane_changed=stock_metrics.lane_changed,
            crashed=stock_metrics.crashed,
            coefficients=config.rewards,
            speed_range_mps=config.speed_range_mps,
            ttc_horizon_s=config.ttc_horizon_s,
        )
        assert info["reward_terms"] == expected and reward == total_reward(expected)
        lane_changes += info["lane_changed"]
    return steps, terminated, truncated, lane_changes


def test_same_seed_and_actions_as_stock_until_truncation():
    steps, terminated, truncated, lane_changes = _lockstep(seed=2, driver=_cautious_driver)
    assert (steps, terminated, truncated) == (400, False, True)
    assert lane_changes >= 3  # the episode exercised the ego's lane changes too


def test_same_seed_and_actions_as_stock_until_collision():
    steps, terminated, _, _ = _lockstep(seed=2, driver=_random_driver)
    assert terminated and steps < 400  # the random driver crashes, and both sims end on the same step


def test_neighbour_index_matches_stock_scan_with_ties():
    env = _make()
    road = env.sim.road
    # Exact ties: two cars level with the ego in its lane, two more level with each other
    # in the next lane, and cars straddling a lane line (on two lanes at once).
    ego = road.vehicles[0]
    lane_y = road.network.get_lane(ego.lane_index).start[1]
    x = float(ego.position[0])
    for dx, dy in [(0.0, 0.0), (0.0, 0.0), (30.0, 4.0), (30.0, 4.0), (12.0, 2.0), (-12.0, 2.5)]:
        road.vehicles.append(IDMVehicle(road, [x + dx, lane_y + dy], 0.0, 20.0))
    index = NeighbourIndex(road)
    lanes = road.network.all_side_lanes(ego.lane_index)
    for vehicle in road.vehicles:
        for lane_index in [None, *lanes]:
            expected = Road.neighbour_vehicles(road, vehicle, lane_index)
            got = index.neighbours(road, vehicle, lane_index or vehicle.lane_index)
            assert got[0] is expected[0] and got[1] is expected[1]


def test_collision_candidates_cover_the_stock_precheck():
    env = _make()
    road = env.sim.road
    rng = np.random.default_rng(0)
    for vehicle in road.vehicles[1:]:  # pile the traffic up so that many pairs are close
        vehicle.position = vehicle.position * np.array([0.02, 1.0]) + rng.normal(0, 2, 2)
    dt = 0.1
    candidates = set(collision_candidates(road.vehicles, dt))
    vehicles = road.vehicles
    needed = {
        (i, j)
        for i in range(len(vehicles))
        for j in range(i + 1, len(vehicles))
        if np.linalg.norm(vehicles[j].position - vehicles[i].position)
        <= (vehicles[i].diagonal + vehicles[j].diagonal) / 2 + vehicles[i].speed * dt
    }
    assert needed and needed <= candidates


def test_fast_observation_equals_stock_on_ties_and_perception_edge():
    env = _make()
    sim = env.sim
    ego = _scene(env, ego_lane=1, ego_speed=25.0,
                 others=[(0, 5.0, 20), (2, 5.0, 22), (2, -5.0, 24), (1, 200.0, 25), (3, 199.0, 25), (0, -30, 25)])
    config = sim.config["observation"]
    fast = FastKinematicObservation(sim, **config).observe()
    stock = KinematicObservation(sim, **config).observe()
    assert np.array_equal(fast, stock)
    assert fast[:, 0].sum() == 5  # ego + 4: not the car at exactly 200 m, nor the one 30 m behind
    assert ego is sim.vehicle


# ---------------------------------------------------------------- reward terms
@pytest.mark.parametrize("change_lane", [0.0, 0.5, 1.0])
def test_forced_lane_change_reward(change_lane):
    env = _make({"change_lane": change_lane})
    _scene(env, ego_lane=1, ego_speed=25.0)
    coefficient = 0.2  # c of the change_lane term in docs/highway.md
    _, reward, _, _, info = env.step(LANE_LEFT)
    assert info["lane_change_action"] and info["lane_changed"]
    assert info["reward_terms"]["change_lane"] == pytest.approx(coefficient * (2 * change_lane - 1))
    lanes = []
    for _ in range(20):
        _, _, _, _, info = env.step(IDLE)
        assert not info["lane_changed"] and info["reward_terms"]["change_lane"] == 0.0
        lanes.append(info["lane"])
    assert lanes[0] == 1 and lanes[-1] == 0  # the car really moved over
    # Steering into the road edge is a lane-change command that changes nothing.
    _, _, _, _, info = env.step(LANE_LEFT)
    assert info["lane_change_action"] and not info["lane_changed"]
    assert info["reward_terms"]["change_lane"] == 0.0
    metrics = env.episode_metrics()
    assert metrics.lane_change_action_ratio == pytest.approx(2 / 22)
    assert metrics.lane_change_ratio == pytest.approx(1 / 22)


def test_slow_down_moves_speed_and_ttc_terms():
    config = HighwayStyleConfig()
    horizon, top = config.ttc_horizon_s, config.rewards.speed
    results = {}
    for speed_param, target in ((0.0, 20.0), (1.0, 30.0)):
        env = _make({"speed": speed_param, "ttc": 1.0})
        # The ego at 30 m/s, 60 m behind a car at 20 m/s in its lane: bumper gap 55 m, closing at 10 m/s.
        ego = _scene(env, ego_lane=2, ego_speed=30.0, others=[(2, 60.0, 20.0)])
        assert time_to_collision_s(env.sim.road, ego, horizon) == pytest.approx(5.5)
        speed_terms, ttcs = [], []
        # SLOWER steps the target speed 30 -> 25, and once there 25 -> 20.
        for action in [SLOWER] + [IDLE] * 25 + [SLOWER] + [IDLE] * 35:
            _, _, terminated, _, info = env.step(action)
            assert not terminated
            terms = info["reward_terms"]
            assert terms["speed"] == pytest.approx(top * max(0.0, 1 - abs(info["speed_mps"] - target) / 10.0))
            assert terms["ttc"] == pytest.approx(config.rewards.ttc * info["ttc_s"] / horizon)
            speed_terms.append(terms["speed"])
            ttcs.append(info["ttc_s"])
        assert info["speed_mps"] == pytest.approx(20.0, abs=0.05)
        # Braking opens the time to collision up to the horizon (the ego no longer closes in).
        assert ttcs[0] < 6.0 and ttcs[-1] == horizon
        results[speed_param] = speed_terms
    # Slowing from 30 to 20 m/s: the slow style's speed term climbs to its top, the fast style's falls to 0.
    assert results[0.0][0] < 0.1 * top and results[0.0][-1] == pytest.approx(top, abs=0.01)
    assert results[1.0][0] > 0.9 * top and results[1.0][-1] == pytest.approx(0.0, abs=0.01)
    assert np.all(np.diff(results[0.0]) >= -1e-12) and np.all(np.diff(results[1.0]) <= 1e-12)


@pytest.mark.parametrize(
    "lane, group",
    [(0, "lane_left"), (1, "lane_middle"), (2, "lane_middle"), (3, "lane_right")],
)
def test_lane_occupancy_reward(lane, group):
    env = _make({group: 1.0})
    _scene(env, ego_lane=lane, ego_speed=25.0)
    for _ in range(5):
        _, _, _, _, info = env.step(IDLE)
        terms = info["reward_terms"]
        assert terms[group] == env.config.rewards.lane
        assert all(terms[name] == 0.0 for name in ("lane_left", "lane_middle", "lane_right") if name != group)
    metrics = env.episode_metrics()
    assert metrics.share(group.removeprefix("lane_")) == 1.0
    # The same lane under another lane preference earns nothing.
    other = "lane_left" if group != "lane_left" else "lane_right"
    env.set_style({other: 1.0})
    _, _, _, _, info = env.step(IDLE)
    assert info["reward_terms"][other] == 0.0 and info["reward_terms"][group] == 0.0


def test_collision_penalty_and_termination():
    env = _make()
    _scene(env, ego_lane=1, ego_speed=25.0, others=[(1, 6.0, 0.0)])
    _, reward, terminated, truncated, info = env.step(IDLE)
    assert terminated and not truncated and info["crashed"]
    assert info["reward_terms"]["collision"] == -1.0
    assert info["episode_metrics"]["crashed"] is True


# ------------------------------------------------------------------- styles
def test_style_from_reset_options_and_from_the_seed():
    env = HighwayStyleEnv()
    obs, info = env.reset(seed=1, options={"style": {"speed": 1.0, "lane_left": 1}})
    expected = HIGHWAY.coerce({"speed": 1.0, "lane_left": 1})
    assert np.array_equal(obs[KINEMATICS:], expected) and np.array_equal(info["style"], expected)
    obs, _ = env.reset(seed=1, options={"style": [0.1, 0.2, 0.3, 0, 0, 1]})
    assert np.allclose(obs[KINEMATICS:], [0.1, 0.2, 0.3, 0, 0, 1])
    # Without a style option the style is drawn, reproducibly from the seed.
    first, _ = env.reset(seed=7)
    again, _ = env.reset(seed=7)
    other, _ = env.reset(seed=8)
    assert np.array_equal(first[KINEMATICS:], again[KINEMATICS:])
    assert not np.array_equal(first[KINEMATICS:], other[KINEMATICS:])
    HIGHWAY.validate(first[KINEMATICS:])


def test_set_style_mid_episode_changes_next_observation_and_reward():
    env = _make({"lane_right": 1.0})
    _scene(env, ego_lane=0, ego_speed=25.0)
    _, _, _, _, info = env.step(IDLE)
    assert info["reward_terms"]["lane_left"] == 0.0
    env.set_style({"lane_left": 1.0})
    obs, _, _, _, info = env.step(IDLE)
    assert np.array_equal(obs[KINEMATICS:], HIGHWAY.coerce({"lane_left": 1.0}))
    assert info["reward_terms"]["lane_left"] == env.config.rewards.lane


@pytest.mark.parametrize(
    "style, name",
    [
        ({"speed": 1.5}, "speed"),
        ({"lane_left": 0.5}, "lane_left"),
        ({"aggression": 1.0}, "aggression"),
        ([0.5, 0.5], "6 values"),
        ({"ttc": float("nan")}, "ttc"),
    ],
)
def test_invalid_style_raises_value_error(style, name):
    env = _make({"speed": 0.2})
    with pytest.raises(ValueError, match=name):
        env.reset(seed=0, options={"style": style})
    with pytest.raises(ValueError, match=name):
        env.set_style(style)
    assert env.style[HIGHWAY.index("speed")] == pytest.approx(0.2)  # unchanged by the failed calls


def test_bad_options_and_config_raise_value_error():
    env = HighwayStyleEnv()
    with pytest.raises(ValueError, match="config"):
        env.reset(options={"config": {}})
    with pytest.raises(ValueError, match="lanes_count"):
        HighwayStyleConfig(lanes_count=2)
    with pytest.raises(ValueError, match="policy_frequency_hz"):
        HighwayStyleConfig(simulation_frequency_hz=15, policy_frequency_hz=10)
    with pytest.raises(ValueError, match="speedy"):
        HighwayStyleEnv(speedy=True)
    with pytest.raises(ValueError, match="action"):
        _make().step(7)


# ------------------------------------------------------- episode metrics, success
def test_episode_metrics_summarise_the_step_metrics():
    env = HighwayStyleEnv(duration_s=3.0)
    env.reset(seed=4, options={"style": {}})
    infos, done = [], False
    actions = iter([FASTER, LANE_RIGHT, IDLE, LANE_LEFT] * 10)
    while not done:
        _, _, terminated, truncated, info = env.step(next(actions))
        infos.append(info)
        done = terminated or truncated
    summary = infos[-1]["episode_metrics"]
    assert summary["steps"] == len(infos)
    assert summary["average_speed_mps"] == pytest.approx(np.mean([i["speed_mps"] for i in infos]))
    assert summary["average_ttc_s"] == pytest.approx(np.mean([i["ttc_s"] for i in infos]))
    assert summary["lane_change_action_ratio"] == pytest.approx(np.mean([i["lane_change_action"] for i in infos]))
    shares = [summary[f"share_{g}"] for g in ("left", "middle", "right")]
    assert sum(shares) == pytest.approx(1.0)
    assert summary["crashed"] == infos[-1]["crashed"]


def test_the_reward_moves_with_the_change_lane_style_by_the_term_alone():
    """The same scene under change_lane 0 and 1: the scalar reward differs by 2 c = 0.4 on the lane change, not after."""
    rewards = {}
    for degree in (0.0, 1.0):
        env = _make({"change_lane": degree})
        _scene(env, ego_lane=1, ego_speed=25.0)
        rewards[degree] = [env.step(action)[1] for action in (LANE_LEFT, IDLE, IDLE)]
        env.close()
    assert rewards[1.0][0] - rewards[0.0][0] == pytest.approx(0.4, abs=1e-9)
    assert rewards[1.0][1:] == pytest.approx(rewards[0.0][1:], abs=1e-9)


def _metrics(**fields) -> EpisodeMetrics:
    base = dict(steps=400, average_speed_mps=25.0, average_ttc_s=8.0, lane_change_action_ratio=0.1,
                lane_change_ratio=0.05, lane_changes_per_min=3.0, share_left=0.2, share_middle=0.6, share_right=0.2,
                crashed=False)
    return EpisodeMetrics(**{**base, **fields})


def test_success_criteria_follow_the_threshold_table():
    fast_low = 27.5  # docs/highway.md: fast is [27.5, 32.5] m/s, rare lane changes at most 5%, long TTC from 8.5 s
    assert evaluate_success(_metrics(average_speed_mps=fast_low), {"speed": 1.0}) == {"speed": True}
    assert evaluate_success(_metrics(average_speed_mps=fast_low - 0.1), {"speed": 1.0}) == {"speed": False}
    assert evaluate_success(_metrics(average_speed_mps=20.0), {"speed": 0.0}) == {"speed": True}
    # Change Lane counts completed changes per minute: one in a 40 s episode (1.5 / min) is still "low",
    # commands that cross no lane line count for nothing.
    assert evaluate_success(_metrics(lane_changes_per_min=1.5), {"change_lane": 0.0})["change_lane"]
    assert not evaluate_success(_metrics(lane_changes_per_min=1.51), {"change_lane": 0.0})["change_lane"]
    assert not evaluate_success(_metrics(lane_changes_per_min=1.5), {"change_lane": 0.5})["change_lane"]
    assert evaluate_success(_metrics(lane_changes_per_min=3.0), {"change_lane": 0.5})["change_lane"]
    assert evaluate_success(_metrics(lane_changes_per_min=4.5), {"change_lane": 0.5})["change_lane"]
    assert not evaluate_success(_metrics(lane_changes_per_min=6.0), {"change_lane": 0.5})["change_lane"]
    assert evaluate_success(_metrics(lane_changes_per_min=6.0), {"change_lane": 1.0})["change_lane"]
    assert evaluate_success(_metrics(lane_changes_per_min=7.5), {"change_lane": 1.0})["change_lane"]
    assert not evaluate_success(_metrics(lane_changes_per_min=4.5, lane_change_action_ratio=0.9),
                                {"change_lane": 1.0})["change_lane"]
    ttc_low = 8.5
    assert evaluate_success(_metrics(average_ttc_s=ttc_low + 0.1), {"ttc": 1.0}) == {"ttc": True}
    assert evaluate_success(_metrics(average_ttc_s=ttc_low - 0.1), {"ttc": 1.0}) == {"ttc": False}
    left = 0.5  # more than half of the steps in the left lane group
    assert evaluate_success(_metrics(share_left=left + 0.01), {"lane_left": 1})["lane_left"]
    assert not evaluate_success(_metrics(share_left=left), {"lane_left": 1})["lane_left"]  # must exceed
    # A Bool at 0 asks for nothing; an instruction needs every named behaviour and no crash.
    assert evaluate_success(_metrics(), {"lane_right": 0}) == {}
    targets = {"speed": 1.0, "lane_left": 1}
    good = _metrics(average_speed_mps=29.0, share_left=0.9, share_middle=0.1, share_right=0.0)
    assert instruction_succeeded(good, targets)
    assert not instruction_succeeded(_metrics(average_speed_mps=29.0, share_left=0.9, crashed=True), targets)
    assert not instruction_succeeded(_metrics(average_speed_mps=24.0, share_left=0.9), targets)
    with pytest.raises(ValueError, match="grip"):
        evaluate_success(good, {"grip": 1.0})
