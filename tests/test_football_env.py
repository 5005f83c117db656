"""The football PettingZoo envs on the real gfootball engine."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from envs.football import grf_5v5_v0, grf_single_player_v0, grf_two_player_v0
from envs.football.features import FeatureLayout
from envs.football.team_view import team_view
from envs.styles import GRF_5V5, GRF_TWO_PLAYER

MODULES = [grf_5v5_v0, grf_single_player_v0, grf_two_player_v0]


@pytest.fixture(scope="module")
def env5():
    env = grf_5v5_v0.parallel_env()
    yield env
    env.close()


def _legal(obs, rng):
    return {agent: int(rng.choice(np.flatnonzero(o["action_mask"]))) for agent, o in obs.items()}


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_pettingzoo_parallel_api(module):
    env = module.parallel_env()
    # The checker samples from the action spaces; they are cached objects, so seeding them here makes its run fixed.
    for index, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(index)
    parallel_api_test(env, num_cycles=150)
    env.close()


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_pettingzoo_seed(module):
    # The seed test samples actions without masks, so illegal ones are replaced by idle.
    parallel_seed_test(lambda: module.parallel_env(invalid_action="idle"), num_cycles=40)


@pytest.mark.parametrize("module,dim", [(grf_single_player_v0, 142), (grf_two_player_v0, 169), (grf_5v5_v0, 221)])
def test_feature_length_follows_table_4(module, dim):
    layout = FeatureLayout(module.SCENARIO.players_per_team, module.SCENARIO.players_per_team)
    assert layout.dim == dim
    env = module.parallel_env()
    obs, _ = env.reset(seed=0)
    assert all(o["observation"].shape == (dim,) for o in obs.values())
    env.close()


def test_5v5_agents_spaces_and_state(env5):
    assert env5.possible_agents == [f"team_{t}_player_{i}" for t in (0, 1) for i in range(4)]
    assert env5.observation_space("team_1_player_3") is env5.observation_space("team_1_player_3")
    obs, _ = env5.reset(seed=3)
    for agent in env5.agents:
        assert env5.observation_space(agent).contains(obs[agent])
    assert env5.state().shape == env5.state_space.shape


def test_features_are_normalised_and_locate_the_agent(env5):
    obs, _ = env5.reset(seed=5)
    rng = np.random.default_rng(0)
    slices = env5.layout.slices()
    largest = 0.0
    for _ in range(150):
        obs, *_ = env5.step(_legal(obs, rng))
        for agent, o in obs.items():
            features = o["observation"]
            assert np.all(np.isfinite(features))
            largest = max(largest, float(np.abs(features).max()))
            # The mask inside the features is the observation's action mask.
            assert np.array_equal(features[slices["available_actions"]], o["action_mask"])
        view = env5._views[env5._team_side[0]]
        position = view.own_pos[view.controlled[0]]
        features = obs["team_0_player_0"]["observation"][slices["controlling_player"]]
        assert features[0] == pytest.approx(position[0], abs=1e-5)
        assert features[1] == pytest.approx(position[1] / 0.42, abs=1e-5)
    assert largest <= 3.0


def test_right_side_view_matches_gfootballs_own_rotation(env5):
    from gfootball.env.observation_rotation import flip_observation

    env5.reset(seed=11)
    rng = np.random.default_rng(1)
    obs = env5.reset(seed=11)[0]
    for _ in range(60):
        obs, *_ = env5.step(_legal(obs, rng))
    raw = env5._engine._core._observation
    flipped = flip_observation(raw, env5._engine._config)
    ours, reference = team_view(raw, 1), team_view(flipped, 0)
    for name in ("own_pos", "own_dir", "opp_pos", "opp_dir", "ball", "ball_dir", "sticky", "controlled"):
        assert np.allclose(getattr(ours, name), getattr(reference, name)), name
    assert (ours.owner, ours.score_own, ours.score_opp) == (reference.owner, reference.score_own, reference.score_opp)
    features_ours, _ = env5._encoder.encode(ours)
    features_reference, _ = env5._encoder.encode(reference)
    assert np.allclose(features_ours, features_reference)


def _same_observation(ours: dict, reference: dict) -> None:
    assert list(ours) == list(reference)
    for key, value in reference.items():
        mine = ours[key]
        assert type(mine) is type(value), key
        if isinstance(value, np.ndarray):
            assert (mine.dtype, mine.shape) == (value.dtype, value.shape), key
            np.testing.assert_array_equal(mine, value, err_msg=key)
        elif isinstance(value, list) and value and isinstance(value[0], np.ndarray):
            assert len(mine) == len(value), key
            for a, b in zip(mine, value):
                assert (a.dtype, a.shape) == (b.dtype, b.shape), key
                np.testing.assert_array_equal(a, b, err_msg=key)
        else:
            assert mine == value and type(mine) is type(value), key


@pytest.mark.parametrize("module", [grf_5v5_v0, grf_two_player_v0], ids=["5v5", "two_player"])
def test_the_engines_observation_reader_builds_gfootballs_own_observation(module):
    # The engine reads the raw observation itself (fewer Python calls); gfootball's core reader, run on the
    # same state after every step, must give the same dict: keys, types, dtypes, shapes and values.
    env = module.parallel_env()
    try:
        rng = np.random.default_rng(5)
        obs = env.reset(seed=4)[0]
        core = env._engine._core
        for _ in range(250):
            obs, _, terminated, truncated, _ = env.step(_legal(obs, rng))
            ours = core._observation
            core._retrieve_observation()
            _same_observation(ours, core._observation)
            if any(terminated.values()) or any(truncated.values()):
                obs = env.reset(seed=int(rng.integers(1000)))[0]
    finally:
        env.close()


def test_sides_are_random_per_episode_and_own_goal_is_always_behind(env5):
    sides = set()
    for seed in range(12):
        _, infos = env5.reset(seed=seed)
        sides.add(infos["team_0_player_0"]["side"])
        assert infos["team_0_player_0"]["side"] != infos["team_1_player_0"]["side"]
        for team in (0, 1):
            keeper_x = env5._views[env5._team_side[team]].own_pos[0, 0]
            assert keeper_x < -0.9  # every team defends the goal at x = -1 in its own view
    assert sides == {"left", "right"}
    _, first = env5.reset(seed=4)
    _, again = env5.reset(seed=4)
    assert first["team_0_player_0"]["side"] == again["team_0_player_0"]["side"]


def test_styles_from_options_per_team_and_agent(env5):
    attack = {"goal": 1.0, "formation": 1.0, "lose_goal": 0.0}
    obs, _ = env5.reset(seed=0, options={"styles": {"team_0": attack, "team_1_player_2": {"pass": 1.0}}})
    expected = GRF_5V5.to_vector(attack, fill_neutral=True)
    assert np.array_equal(obs["team_0_player_3"]["style"], expected)
    assert obs["team_1_player_2"]["style"][GRF_5V5.index("pass")] == 1.0
    # Without options each team draws its own style, the same for all its players.
    obs, _ = env5.reset(seed=1)
    assert np.array_equal(obs["team_0_player_0"]["style"], obs["team_0_player_3"]["style"])
    assert not np.array_equal(obs["team_0_player_0"]["style"], obs["team_1_player_0"]["style"])


def test_set_style_mid_episode_changes_observation_and_reward_weights(env5):
    obs, _ = env5.reset(seed=2, options={"style": {"hold_ball": 0.0}})
    env5.set_style("team_0", {"hold_ball": 1.0})
    obs, rewards, _, _, infos = env5.step({agent: 0 for agent in env5.agents})
    assert obs["team_0_player_1"]["style"][GRF_5V5.index("hold_ball")] == 1.0
    assert obs["team_1_player_1"]["style"][GRF_5V5.index("hold_ball")] == 0.0
    assert infos["team_0_player_1"]["reward_terms"]["hold_ball"] in (0.0, pytest.approx(0.001))
    assert infos["team_1_player_1"]["reward_terms"]["hold_ball"] == 0.0
    with pytest.raises(ValueError, match="outside"):
        env5.set_style("team_0", {"goal": 1.5})
    with pytest.raises(ValueError, match="unknown style target"):
        env5.set_style("team_7", {"goal": 1.0})


def test_reward_is_the_hand_computed_sum_of_the_switched_on_terms(env5):
    """Only hold_ball switched on (directions neutral): team_0 earns 0.001 per step its side owns the ball, team_1 nothing."""
    off = {name: 0.0 for name in GRF_5V5.names} | {"formation": 0.5, "spacing": 0.5}
    obs, infos = env5.reset(seed=6, options={"styles": {"team_0": off | {"hold_ball": 1.0}, "team_1": off}})
    side = ("left", "right").index(infos["team_0_player_0"]["side"])
    rng = np.random.default_rng(6)
    owned = 0
    for _ in range(120):
        obs, rewards, *_ = env5.step(_legal(obs, rng))
        holds = env5._engine.last_observation["ball_owned_team"] == side
        owned += holds
        for agent in env5.agents:
            expected = 0.001 * holds if agent.startswith("team_0") else 0.0
            assert rewards[agent] == pytest.approx(expected, abs=1e-12), agent
    assert 0 < owned < 120  # both cases were seen


def test_bad_actions_get_clear_errors(env5):
    obs, _ = env5.reset(seed=0)
    actions = {agent: 0 for agent in env5.agents}
    with pytest.raises(ValueError, match="unknown agent"):
        env5.step({**actions, "referee": 0})
    with pytest.raises(ValueError, match="no action for agent"):
        env5.step({a: 0 for a in env5.agents[1:]})
    with pytest.raises(ValueError, match="integer in 0..18"):
        env5.step({**actions, "team_0_player_0": 19})
    masked = {agent: int(np.flatnonzero(o["action_mask"] == 0)[0]) for agent, o in obs.items()
              if (o["action_mask"] == 0).any()}
    agent, action = next(iter(masked.items()))
    with pytest.raises(ValueError, match="masked"):
        env5.step({**actions, agent: action})
    # The env is still usable after rejected input.
    env5.step(actions)


def test_idle_replacement_is_explicit_and_reported():
    env = grf_single_player_v0.parallel_env(invalid_action="idle")
    obs, _ = env.reset(seed=0)
    agent = env.agents[0]
    masked = np.flatnonzero(obs[agent]["action_mask"] == 0)
    _, _, _, _, infos = env.step({agent: int(masked[0])})
    assert infos[agent]["replaced_action"] == int(masked[0])
    env.close()


def test_builtin_ai_opponent_leaves_four_agents():
    env = grf_5v5_v0.parallel_env(opponent="builtin_ai", opponent_difficulty=1.0)
    obs, _ = env.reset(seed=0)
    assert env.agents == [f"team_0_player_{i}" for i in range(4)]
    rng = np.random.default_rng(0)
    for _ in range(30):
        obs, rewards, *_ = env.step(_legal(obs, rng))
    assert set(rewards) == set(env.possible_agents)
    env.close()
    with pytest.raises(ValueError, match="difficulty"):
        grf_5v5_v0.parallel_env(opponent="builtin_ai", opponent_difficulty=2.0)


def test_episode_end_reports_each_teams_metrics():
    env = grf_two_player_v0.parallel_env()
    obs, _ = env.reset(seed=0, options={"style": GRF_TWO_PLAYER.neutral()})
    rng = np.random.default_rng(0)
    steps, infos = 0, {}
    while env.agents:
        obs, _, terminations, truncations, infos = env.step(_legal(obs, rng))
        steps += 1
    assert steps <= 400
    assert all(terminations.values())
    metrics = infos["team_0_player_0"]["episode_metrics"]
    expected = {"win", "score", "goals_conceded", "shots", "passes", "hold_ball", "goal_area_shots",
                "penalty_area_shots", "possession_won", "possession_lost", "spacing", "formation",
                "run_ratio", "dribble_ratio", "sprint_ratio"}
    assert expected <= set(metrics["team_0"]) and expected <= set(metrics["team_1"])
    assert metrics["team_0"]["score"] == metrics["team_1"]["goals_conceded"]
    with pytest.raises(ValueError, match="episode is over"):
        env.step({})
    env.close()


@pytest.mark.parametrize("module, agent", [(grf_two_player_v0, "team_0_player_1"), (grf_5v5_v0, "team_1_player_2")])
def test_a_sent_off_player_ends_the_episode_with_the_last_observation(module, agent):
    # gfootball answers a red card to an agent's player by leaving that agent controlling nobody (player -1;
    # seen with the single-player teacher sliding into the defender until its second yellow). The engine
    # steps for real; the send-off is written into the observation it returns.
    env = module.parallel_env()
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs, *_ = env.step(_legal(obs, rng))
    team, slot = agent.rsplit("_player_", 1)
    side = env.team_side(team)
    real_step = env._engine.step

    def step_with_red_card(left, right):
        raw = dict(real_step(left, right))
        controlled = np.array(raw[f"{side}_agent_controlled_player"])
        controlled[int(slot)] = -1
        raw[f"{side}_agent_controlled_player"] = controlled
        return raw

    env._engine.step = step_with_red_card
    before = obs
    obs, rewards, terminations, truncations, infos = env.step(_legal(obs, rng))
    assert all(terminations.values()) and not any(truncations.values()) and env.agents == []
    assert infos[agent]["sent_off"] is True
    assert sum(info.get("sent_off", False) for info in infos.values()) == 1
    assert "episode_metrics" in infos[agent]
    for name, observation in obs.items():  # still the shape the policy reads
        assert observation["observation"].shape == before[name]["observation"].shape
        np.testing.assert_array_equal(observation["observation"], before[name]["observation"])
    assert set(rewards) == set(env.possible_agents)
    with pytest.raises(ValueError, match="episode is over"):
        env.step({})
    env.close()
