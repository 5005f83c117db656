"""Clients from the neighbouring libraries run real steps on our envs.

Stable-Baselines3 PPO and sb3-contrib MaskablePPO on every gymnasium id,
SuperSuit's vector envs and pickle copies of the plain PettingZoo env, the
env's own rendering, and a BenchMARL MAPPO experiment. Each run is a few
hundred steps: enough to go through collection, an update and a reset path.
"""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the gymnasium ids)
from envs import registry
from envs.football import grf_single_player_v0, grf_two_player_v0
from envs.football.engine import N_ACTIONS

FOOTBALL_IDS = ["lcmsp/GRFSinglePlayer-v0", "lcmsp/GRFTwoPlayer-v0", "lcmsp/GRF5v5-v0"]
ALL_IDS = ["lcmsp/HighwayStyle-v0", *FOOTBALL_IDS]
STEPS = 256  # two rollouts of 128 steps, so one update runs between them


def _sb3_kwargs() -> dict:
    return {"n_steps": 128, "batch_size": 64, "n_epochs": 1, "seed": 0, "device": "cpu",
            "policy_kwargs": {"net_arch": [32]}}


def _highway_mask(env: gym.Env) -> np.ndarray:
    """highway-env's own available actions (a lane change off the road, faster at top speed are not)."""
    mask = np.zeros(env.action_space.n, dtype=bool)
    mask[env.unwrapped.sim.action_type.get_available_actions()] = True
    return mask


# ------------------------------------------------------------------ Stable-Baselines3
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sb3_ppo_trains_on_every_id(env_id):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env(env_id, n_envs=1, seed=0)  # gymnasium passes render_mode=None
    policy = "MlpPolicy" if "Highway" in env_id else "MultiInputPolicy"
    model = PPO(policy, vec, **_sb3_kwargs())
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(STEPS)
    assert model.num_timesteps == STEPS
    assert any(not torch.equal(a, b) for a, b in zip(before, model.policy.parameters()))  # an update ran
    observations = model.rollout_buffer.observations
    if isinstance(observations, dict):  # football: SB3 stored the mask rows it was shown
        assert set(np.unique(observations["action_mask"])) <= {0.0, 1.0}
    vec.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_maskable_ppo_only_takes_legal_actions(env_id):
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.wrappers import ActionMasker
    from stable_baselines3.common.env_util import make_vec_env

    if "Highway" in env_id:
        vec = make_vec_env(env_id, n_envs=1, seed=0, wrapper_class=ActionMasker,
                           wrapper_kwargs={"action_mask_fn": _highway_mask})
    else:  # an illegal action would be a ValueError inside the env, failing the run
        vec = make_vec_env(env_id, n_envs=1, seed=0, env_kwargs={"invalid_action": "raise"})
    policy = "MlpPolicy" if "Highway" in env_id else "MultiInputPolicy"
    model = MaskablePPO(policy, vec, **_sb3_kwargs())
    model.learn(STEPS)
    assert model.num_timesteps == STEPS
    buffer = model.rollout_buffer
    masks = buffer.action_masks.reshape(buffer.buffer_size, -1).astype(bool)
    actions = buffer.actions.reshape(buffer.buffer_size, -1).astype(int)
    width = masks.shape[1] // actions.shape[1]  # 19 per football player, 5 in highway
    assert masks.shape[1] == width * actions.shape[1]
    for row_mask, row_actions in zip(masks, actions):
        assert all(row_mask[i * width + a] for i, a in enumerate(row_actions))
    if "Highway" not in env_id:  # the stored masks are the env's: some action was masked at some step
        assert not masks.all()
        np.testing.assert_array_equal(masks[:1], np.asarray(buffer.observations["action_mask"][:1]).reshape(1, -1))
    vec.close()


@pytest.mark.parametrize("env_id", FOOTBALL_IDS)
def test_action_masks_are_the_observed_masks_row_after_row(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=3)
    players = 1 if obs["action_mask"].ndim == 1 else obs["action_mask"].shape[0]
    for _ in range(5):
        masks = env.unwrapped.action_masks()
        assert masks.dtype == bool and masks.shape == (players * N_ACTIONS,)
        np.testing.assert_array_equal(masks, np.asarray(obs["action_mask"]).ravel() == 1)
        obs, *_ = env.step(env.action_space.sample())
    env.close()


# ------------------------------------------------------------------ pickling, SuperSuit
def test_plain_parallel_env_pickles_as_its_recipe():
    import cloudpickle  # what SuperSuit and Ray use

    env = grf_single_player_v0.parallel_env(invalid_action="idle", opponent_difficulty=0.7)
    env.reset(seed=0)
    for copier in (lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy,
                   lambda e: cloudpickle.loads(cloudpickle.dumps(e))):
        clone = copier(env)
        assert clone is not env and clone._engine is not env._engine
        assert clone.agents == []  # a fresh env, not yet reset
        obs, _ = clone.reset(seed=0)
        agent = clone.possible_agents[0]
        assert clone.observation_space(agent).contains(obs[agent])
        assert clone._difficulty == 0.7
        illegal = int(np.flatnonzero(obs[agent]["action_mask"] == 0)[0])
        _, _, _, _, infos = clone.step({agent: illegal})
        assert infos[agent]["replaced_action"] == illegal  # the copy kept invalid_action="idle"
        clone.close()
    env.close()


@pytest.mark.timeout(120)  # a crashed SuperSuit worker process can leave the parent waiting
def test_supersuit_vectorises_the_plain_dict_env_in_worker_processes():
    import supersuit as ss

    template = grf_two_player_v0.parallel_env()  # invalid_action="raise": a wrong mask fails the step
    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(template), 2, num_cpus=2, base_class="gymnasium")
    assert vec.num_envs == 4  # 2 games x 2 agents
    obs, _ = vec.reset(seed=0)
    assert obs["observation"].shape == (4, 169) and obs["action_mask"].shape == (4, N_ACTIONS)
    rng = np.random.default_rng(0)
    clock_index = template.layout.slices()["match_state"].start
    clock = obs["observation"][:, clock_index].copy()
    for step in range(1, 21):
        actions = np.array([rng.choice(np.flatnonzero(row)) for row in obs["action_mask"]])
        obs, rewards, terminations, _, _ = vec.step(actions)
        assert rewards.shape == (4,) and not terminations.any()
        # every game advanced one engine step (the clock feature is steps left / game duration)
        np.testing.assert_allclose(obs["observation"][:, clock_index], clock - step / 400, atol=1e-4)
    vec.close()
    template.close()


# ------------------------------------------------------------------ rendering
def test_rgb_array_render_draws_our_player_where_the_engine_has_him():
    env = gym.make("lcmsp/GRFSinglePlayer-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step(0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (372, 640, 3)  # 640 wide, pitch and text bands
    x, y = env.unwrapped.parallel_env.raw_observation()["left_team"][1]  # our player (0 is the keeper)
    # 16 px margin, a 608 x 255 px pitch below a 26 px header: pitch x in [-1, 1], y in [-0.42, 0.42]
    px, py = 16 + (x + 1) / 2 * 608, 26 + 16 + (y + 0.42) / 0.84 * 255
    patch = frame[int(py) - 2:int(py) + 3, int(px) - 2:int(px) + 3]
    assert np.all(patch == (220, 30, 30), axis=-1).mean() > 0.5  # team_0 is red
    env.close()


def test_render_modes_are_checked_and_none_renders_nothing():
    with pytest.raises(ValueError, match="render_mode must be None or one of \\['rgb_array'\\]"):
        grf_single_player_v0.parallel_env(render_mode="human")
    env = grf_single_player_v0.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode='rgb_array'"):
        assert env.render() is None
    env.close()


# ------------------------------------------------------------------ BenchMARL
@pytest.mark.timeout(300)
def test_benchmarl_mappo_runs_iterations_on_two_player(tmp_path):
    pytest.importorskip("benchmarl")
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from envs.benchmarl_tasks import football_task

    config = ExperimentConfig.get_from_yaml()
    config.max_n_iters, config.max_n_frames = 2, None
    config.on_policy_collected_frames_per_batch = 200
    config.on_policy_n_envs_per_worker = 2
    config.on_policy_n_minibatch_iters, config.on_policy_minibatch_size = 1, 100
    config.evaluation = config.render = config.create_json = config.checkpoint_at_end = False
    config.checkpoint_interval = 0
    config.loggers = ["csv"]
    config.save_folder = str(tmp_path)
    model = MlpConfig.get_from_yaml()
    model.num_cells = [32]
    experiment = Experiment(task=football_task("grf_two_player_v0"), algorithm_config=MappoConfig.get_from_yaml(),
                            model_config=model, critic_model_config=model, seed=0, config=config)
    policy_before = [p.detach().clone() for p in experiment.policy.parameters()]
    experiment.run()
    assert experiment.n_iters_performed == 2 and experiment.total_frames == 400
    assert any(not (a == b).all() for a, b in zip(policy_before, experiment.policy.parameters()))
    # the policy reads each agent's features, style and mask; MAPPO's centralized critic the global state
    assert set(experiment.policy.in_keys) >= {("team_0_player", "observation", "observation"),
                                              ("team_0_player", "observation", "style"),
                                              ("team_0_player", "action_mask")}
    assert list(experiment.losses["team_0_player"].critic_network.in_keys) == ["state"]
