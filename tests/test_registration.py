"""Every registration path for other codebases runs real steps on the real engines.

gymnasium ids, the PettingZoo creators by name, SuperSuit's vector envs over the
flat observation, RLlib (slow: Ray start-up and two PPO iterations) and TorchRL.
"""

from __future__ import annotations

import importlib.util
import pickle
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import envs  # noqa: F401  (registers the gymnasium ids)
from envs import registry
from envs.football.engine import N_ACTIONS
from envs.football.single_agent import FootballTeamEnv
from envs.styles import StyleGenerator, get_spec

ROOT = Path(__file__).resolve().parents[1]
FOOTBALL_IDS = {  # id -> (scenario, players)
    "lcmsp/GRFSinglePlayer-v0": ("grf_single_player_v0", 1),
    "lcmsp/GRFTwoPlayer-v0": ("grf_two_player_v0", 2),
    "lcmsp/GRF5v5-v0": ("grf_5v5_v0", 4),
}


# scenario -> (a style parameter whose term depends on positions only, its scale, whether it is a front-third flag)
POSITIONAL = {"grf_single_player_v0": ("area_x_front", 0.01, True), "grf_two_player_v0": ("formation_press", 0.01, True),
              "grf_5v5_v0": ("formation", 0.001, False)}
NEUTRAL_DIRECTIONS = {"grf_5v5_v0": {"spacing": 0.5}}


def _steps_left(env, observation: np.ndarray) -> np.ndarray:
    """The match clock (steps left) in a feature vector or a batch of them, as engine steps."""
    base = env.unwrapped
    return observation[..., base.layout.slices()["match_state"].start] * base.scenario.game_duration


def _legal(mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One legal action per row of a (k, 19) mask."""
    mask = np.atleast_2d(mask)
    return np.array([rng.choice(np.flatnonzero(row)) for row in mask])


# ------------------------------------------------------------------ gymnasium
def test_highway_id_makes_the_style_env_and_steps():
    env = gym.make("lcmsp/HighwayStyle-v0", vehicles_count=10)
    obs, info = env.reset(seed=0, options={"style": {"speed": 1.0}})
    assert env.observation_space.contains(obs)
    x0 = env.unwrapped.sim.vehicle.position[0]
    for _ in range(3):
        obs, _, _, _, info = env.step(3)  # FASTER
    assert env.unwrapped.sim.vehicle.position[0] > x0
    assert obs[-len(info["style"]):] == pytest.approx(info["style"])
    env.close()


@pytest.mark.parametrize("env_id", sorted(FOOTBALL_IDS))
def test_football_ids_pass_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", sorted(FOOTBALL_IDS))
def test_football_ids_control_the_team_with_styles_and_masks(env_id):
    scenario, players = FOOTBALL_IDS[env_id]
    env = gym.make(env_id, invalid_action="raise")
    base: FootballTeamEnv = env.unwrapped
    spec = get_spec(base.parallel_env.scenario.spec_name)
    if players == 1:
        assert env.action_space == gym.spaces.Discrete(N_ACTIONS)
    else:
        assert env.action_space == gym.spaces.MultiDiscrete([N_ACTIONS] * players)
    assert base.parallel_env.scenario.name == scenario
    assert base.parallel_env.possible_agents == [f"team_0_player_{i}" for i in range(players)]

    style = StyleGenerator(spec, seed=0).sample()
    obs, info = env.reset(seed=1, options={"style": style})
    assert env.observation_space.contains(obs)
    assert set(obs) == {"observation", "action_mask", "style"}
    assert np.allclose(obs["style"], np.broadcast_to(spec.coerce(style), obs["style"].shape))
    assert set(info["players"]) == set(base.players)

    rng = np.random.default_rng(0)
    clock = _steps_left(base.parallel_env, obs["observation"])
    # One positional term switched on, every other style parameter off (directions neutral): the reward is
    # that term, worked out from the raw observation, plus basic terms only on a goal or a change of possession.
    term, scale, third = POSITIONAL[scenario]
    base.set_style(spec.to_vector({name: 0.0 for name in spec.names} | NEUTRAL_DIRECTIONS.get(scenario, {}) | {term: 1.0}))
    sign = 1.0 if base.parallel_env.team_side("team_0") == "left" else -1.0
    owner = None
    for step in range(1, 11):
        action = _legal(obs["action_mask"], rng)  # "raise": a wrong mask would fail here
        obs, reward, terminated, truncated, info = env.step(action[0] if players == 1 else action)
        assert env.observation_space.contains(obs)
        assert not truncated
        if terminated:
            break
        np.testing.assert_allclose(_steps_left(base.parallel_env, obs["observation"]), clock - step, atol=1e-3)
        raw = base.parallel_env._engine.last_observation
        side = 0 if sign > 0 else 1
        mean_x = sign * float(np.mean(raw[("left_team", "right_team")[side]][1:, 0]))
        value = (mean_x >= 1 / 3) if third else mean_x
        previous, owner = owner, raw["ball_owned_team"] if raw["ball_owned_team"] != -1 else owner
        if previous == owner or scenario == "grf_5v5_v0":  # no possession change: no basic term can fire
            assert reward == pytest.approx(scale * value, abs=1e-9), step

    obs, _ = env.reset(seed=1)
    base.set_style(np.zeros(spec.dim, dtype=np.float32))
    action = _legal(obs["action_mask"], rng)
    obs, *_ = env.step(action[0] if players == 1 else action)
    assert not obs["style"].any()
    illegal = np.array([np.flatnonzero(row == 0)[0] for row in np.atleast_2d(obs["action_mask"])])
    with pytest.raises(ValueError, match="masked"):
        env.step(illegal[0] if players == 1 else illegal)
    env.close()


def test_single_player_id_defaults_to_replacing_illegal_actions_by_idle():
    env = gym.make("lcmsp/GRFSinglePlayer-v0")
    obs, _ = env.reset(seed=2)
    illegal = int(np.flatnonzero(obs["action_mask"] == 0)[0])
    _, _, _, _, info = env.step(illegal)
    assert info["players"]["team_0_player_0"]["replaced_action"] == illegal
    env.close()


# ------------------------------------------------------------------ PettingZoo creators
@pytest.mark.parametrize("name", registry.FOOTBALL_ENVS)
def test_creators_by_name_build_each_scenario(name):
    module = registry.football_module(name)
    env = registry.parallel_env(name, invalid_action="idle")
    assert env.scenario is module.SCENARIO
    obs, _ = env.reset(seed=0)
    obs, rewards, *_ = env.step({agent: 0 for agent in env.agents})
    assert set(rewards) == set(env.possible_agents)
    env.close()
    api_test(registry.aec_env(name), num_cycles=5)


def test_unknown_name_is_a_sentence():
    with pytest.raises(ValueError, match="known: grf_single_player_v0"):
        registry.parallel_env("grf_11v11_v0")


# ------------------------------------------------------------------ flat observation
def test_flat_observation_splits_back_to_the_same_trajectory():
    plain = registry.parallel_env("grf_two_player_v0")
    flat = registry.flat_parallel_env("grf_two_player_v0")
    agent = flat.possible_agents[0]
    dims = [plain.layout.dim, plain.spec.dim, N_ACTIONS]
    assert flat.observation_space(agent).shape == (sum(dims),)
    assert flat.observation_space(agent) is flat.observation_space(agent)

    options = {"style": StyleGenerator(plain.spec, seed=1).sample()}
    plain_obs, _ = plain.reset(seed=3, options=options)
    flat_obs, _ = flat.reset(seed=3, options=options)
    rng = np.random.default_rng(1)
    for _ in range(15):
        for a in plain.agents:
            assert flat.observation_space(a).contains(flat_obs[a])
            back = flat.split(flat_obs[a])
            for key, value in plain_obs[a].items():
                assert back[key].dtype == value.dtype
                np.testing.assert_array_equal(back[key], value)
            np.testing.assert_array_equal(flat_obs[a][-N_ACTIONS:], plain_obs[a]["action_mask"])
        actions = {a: int(_legal(plain_obs[a]["action_mask"], rng)[0]) for a in plain.agents}
        plain_obs, *_ = plain.step(actions)
        flat_obs, *_ = flat.step(actions)
    plain.close()
    flat.close()


def test_flat_env_passes_the_parallel_api_test():
    # The API test samples without masks, so illegal actions are replaced by idle.
    parallel_api_test(registry.flat_parallel_env("grf_single_player_v0", invalid_action="idle"), num_cycles=50)


def test_flat_env_pickles_as_its_recipe():
    env = registry.flat_parallel_env("grf_single_player_v0", invalid_action="idle")
    env.reset(seed=0)
    copy = pickle.loads(pickle.dumps(env))
    assert copy is not env and copy.unwrapped is not env.unwrapped
    agent = copy.possible_agents[0]
    assert copy.observation_space(agent) == env.observation_space(agent)
    obs, _ = copy.reset(seed=0)
    assert copy.observation_space(agent).contains(obs[agent])
    illegal = int(np.flatnonzero(copy.split(obs[agent])["action_mask"] == 0)[0])
    _, _, _, _, infos = copy.step({agent: illegal})
    assert infos[agent]["replaced_action"] == illegal  # the copy kept invalid_action="idle"
    wrapped = pickle.loads(pickle.dumps(registry.FlatObservationEnv(registry.parallel_env("grf_single_player_v0"))))
    assert wrapped.observation_space(agent) == env.observation_space(agent)
    for e in (env, copy, wrapped):
        e.close()


# ------------------------------------------------------------------ SuperSuit
@pytest.mark.timeout(120)  # a crashed SuperSuit worker process can leave the parent waiting
@pytest.mark.parametrize("num_cpus", [0, 2])
def test_supersuit_vector_env_shares_one_policy_over_agents(num_cpus):
    import supersuit as ss

    name, n_copies = "grf_two_player_v0", 2
    template = registry.flat_parallel_env(name)  # invalid_action="raise": a wrong mask fails the step
    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(template), n_copies, num_cpus=num_cpus,
                                base_class="gymnasium")
    n_agents = len(template.possible_agents)
    assert vec.num_envs == n_copies * n_agents
    assert vec.observation_space == template.observation_space(template.possible_agents[0])
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (n_copies * n_agents,) + vec.observation_space.shape
    rng = np.random.default_rng(2)
    clock = _steps_left(template, obs)
    for step in range(1, 21):
        parts = template.split(obs)
        assert set(np.unique(parts["action_mask"])) <= {0, 1} and parts["action_mask"].any(axis=1).all()
        obs, rewards, terminations, truncations, infos = vec.step(_legal(parts["action_mask"], rng))
        assert rewards.shape == (vec.num_envs,)
        if terminations.any():
            break
        np.testing.assert_allclose(_steps_left(template, obs), clock - step, atol=1e-3)
        assert "reward_terms" in infos[0]
    vec.close()
    template.close()


# ------------------------------------------------------------------ TorchRL
def test_torchrl_pettingzoo_wrapper_rollout():
    from torchrl.envs import PettingZooWrapper

    pz = registry.ArrayInfoEnv(registry.parallel_env("grf_single_player_v0"))  # invalid_action="raise"
    env = PettingZooWrapper(env=pz, return_state=True, categorical_actions=True, seed=0)
    group = "team_0_player"
    assert env.group_map == {group: ["team_0_player_0"]}
    rollout = env.rollout(25)  # random actions from the action spec, which the env masks with action_mask
    n = rollout.batch_size[0]
    base = pz.unwrapped
    features = rollout["next", group, "observation", "observation"]
    assert features.shape == (n, 1, base.layout.dim)
    assert rollout[group, "observation", "style"].shape == (n, 1, base.spec.dim)
    assert rollout["next", "state"].shape == (n,) + base.state_space.shape
    actions, masks = rollout[group, "action"], rollout[group, "action_mask"]
    assert not masks.all()  # some actions were illegal ...
    assert masks.gather(-1, actions.unsqueeze(-1)).all()  # ... and none was sampled
    clock = _steps_left(base, rollout[group, "observation", "observation"].numpy())
    np.testing.assert_allclose(_steps_left(base, features.numpy()), clock - 1, atol=1e-3)
    assert base.raw_observation()["steps_left"] == pytest.approx(_steps_left(base, features[-1].numpy()).item(), abs=1e-3)
    terms = rollout["next", group, "info", "reward_terms"]
    assert terms.shape == (n, 1, len(pz.reward_term_names))
    np.testing.assert_allclose(terms.sum(-1, keepdim=True).numpy(), rollout["next", group, "reward"].numpy(),
                               atol=1e-5)
    env.close()


def test_torchrl_env_by_name_has_the_same_specs():
    env = registry.torchrl_env("grf_two_player_v0", seed=1)
    assert env.group_map == {"team_0_player": ["team_0_player_0", "team_0_player_1"]}
    rollout = env.rollout(3)
    assert env.observation_spec.is_in(rollout[-1].select(*env.observation_spec.keys(True, True)))
    assert rollout["team_0_player", "action"].shape == (rollout.batch_size[0], 2)
    env.close()


# ------------------------------------------------------------------ RLlib
def _rllib_script():
    spec = importlib.util.spec_from_file_location("rllib_football", ROOT / "scripts" / "rllib_football.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the script runs
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_rllib_trains_a_shared_masked_policy(ray_session):
    import torch

    script = _rllib_script()
    args = script.RLlibFootballArgs(iterations=2, train_batch_size=200, minibatch_size=100, num_epochs=1)
    algo = script.build_config(args).build_algo()
    try:
        module = algo.get_module(script.POLICY)
        before = {k: v.clone() for k, v in module.state_dict().items()}
        summaries = script.train(algo, args.iterations)
        after = module.state_dict()

        env = registry.flat_parallel_env(args.scenario)
        obs, _ = env.reset(seed=4)
        flat = torch.as_tensor(np.stack(list(obs.values())))
        logits = module.forward_inference({"obs": flat})["action_dist_inputs"]
        env.close()
    finally:
        algo.stop()

    assert [s["iteration"] for s in summaries] == [1, 2]
    assert summaries[-1]["env_steps_sampled"] >= 2 * args.train_batch_size
    assert summaries[-1]["policy_steps_trained"] > 0
    assert all(np.isfinite([s["policy_loss"], s["vf_loss"], s["entropy"]]).all() for s in summaries)
    assert any(not torch.equal(before[k], after[k]) for k in before)  # the shared policy was updated
    probabilities = torch.softmax(logits, dim=-1)
    mask = flat[:, -N_ACTIONS:]
    assert torch.all(probabilities[mask == 0] == 0)
    assert torch.allclose(probabilities.sum(-1), torch.ones(len(flat)))
