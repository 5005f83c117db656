"""DAgger imitation of the scripted highway driver (marl.imitation, `lcmsp imitate`), end to end on the real env."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from envs.highway.driver import StyleDriver
from lcmsp.cli import main
from marl.checkpoint import load_file, load_inference_policy
from marl.config import TrainConfig
from marl.imitation import Imitation, ImitationConfig, discounted_returns

# Few vehicles keep the drives short to simulate; the driver's rules are the same.
SMALL = ["--scenario", "highway", "--env_version", "2", "--styles.traffic_vehicles", "5", "--critic.per_term", "true",
         "--network.value_norm", "true", "--network.hidden", "64", "--seed", "3"]


def test_discounted_returns_by_hand():
    rewards = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 1.0]], dtype=np.float32)
    # gamma 0.5: the last step's rewards; then 0 + 0.5 * 3, 2 + 0.5 * 1; then 1 + 0.5 * 1.5, 0 + 0.5 * 2.5
    assert discounted_returns(rewards, 0.5).tolist() == [[1.75, 1.25], [1.5, 2.5], [3.0, 1.0]]


def _teacher_agreement(policy, seed: int) -> float:
    """Share of a fresh teacher drive's steps where the policy's greedy action is the teacher's."""
    from envs.highway.parallel import HighwayParallelEnv
    from envs.highway.style_env_v1 import HighwayStyleConfigV1
    from envs.highway.style_env_v2 import HighwayStyleEnvV2

    env = HighwayParallelEnv(HighwayStyleEnvV2(HighwayStyleConfigV1(vehicles_count=5)))
    observations, _ = env.reset(seed=seed, options={"style": {"speed": 1.0, "lane_middle": 1}})
    driver, same, steps = StyleDriver(), 0, 0
    while env.agents:
        label = driver.act(env)
        same += policy.act(observations, deterministic=True)["ego"] == label
        steps += 1
        observations, *_ = env.step({"ego": label})
    return same / steps


def test_teacher_agreement_counts_the_policy_s_most_likely_action_and_its_probability_per_group():
    """A network that always puts all its weight on FASTER (3) agrees with the driver exactly where the driver
    presses FASTER, with probability 1 there and 0 elsewhere, in every group the kind function names."""
    from marl.adapters import make_adapter
    from marl.config import NetworkConfig
    from marl.imitation import teacher_agreement
    from marl.networks import StyleActorCritic

    adapter = make_adapter("highway", 2, vehicles_count=5)
    net = StyleActorCritic(adapter.obs_dim, adapter.style_dim, adapter.n_actions, adapter.n_ids, adapter.state_dim,
                           NetworkConfig(hidden=16, style_hidden=8))
    with torch.no_grad():
        last = net.policy_head[-1]
        last.weight.zero_()
        last.bias.copy_(torch.tensor([-50.0, -50.0, -50.0, 50.0, -50.0]))
    labels: list[int] = []

    def kind_of(env, slot: int, action: int) -> tuple[str, str]:
        labels.append(action)
        return ("fast" if action == 3 else "other"), str(action)

    try:
        groups = teacher_agreement(net, adapter, StyleDriver(), [0, 1], kind_of=kind_of, max_steps=15)
    finally:
        adapter.close()
    faster = sum(label == 3 for label in labels)
    assert groups["all"]["states"] == len(labels) == 30
    assert groups["all"]["greedy"] == pytest.approx(faster / 30) and groups["all"]["prob"] == pytest.approx(faster / 30)
    assert 0 < faster < 30  # the driver does more than press FASTER, so both groups are there
    assert groups["fast"] == {"states": faster, "greedy": 1.0, "prob": pytest.approx(1.0)}
    assert groups["fast/3"]["states"] == faster
    assert groups["other"]["greedy"] == 0.0 and groups["other"]["prob"] == pytest.approx(0.0, abs=1e-6)


def test_imitate_writes_a_policy_that_drives_like_the_teacher_and_train_starts_from_it(tmp_path, capsys):
    run = tmp_path / "imitate"
    assert main(["imitate", *SMALL, "--run-dir", str(run), "--rounds", "2", "--episodes", "3", "--epochs", "6"]) == 0
    lines = [json.loads(line) for line in (run / "imitation.jsonl").read_text().splitlines()]
    assert [line["round"] for line in lines] == [0, 1]
    assert [line["teacher_share"] for line in lines] == [1.0, 0.5]
    assert lines[1]["states"] == lines[0]["steps"] + lines[1]["steps"]  # the rounds' states are kept
    policy = load_inference_policy(run)
    assert policy.env_version == 2
    untrained = Imitation(TrainConfig.for_scenario("highway", env_version=2, seed=3, **{"network.hidden": 64}),
                          tmp_path / "untrained")
    before = _teacher_agreement(load_inference_policy_from(untrained), seed=11)
    after = _teacher_agreement(policy, seed=11)
    assert after > 0.8 and after > before + 0.3
    # The critic learnt the returns' scale: PopArt statistics moved off their initial (0, 1).
    weights = load_file(run)["weights"]
    assert not torch.allclose(weights["value_scale"], torch.ones_like(weights["value_scale"]))

    trained = tmp_path / "train"
    assert main(["train", *SMALL, "--run-dir", str(trained), "--init_from", str(run), "--updates", "1",
                 "--rollout.num_workers", "0", "--rollout.envs_per_worker", "1", "--rollout.batch_size", "64",
                 "--rollout.trajectory_length", "64", "--no-progress"]) == 0
    assert "init_from" in capsys.readouterr().err


def test_a_greedy_copy_is_played_greedily_in_its_own_dagger_rounds_and_says_so_in_its_file(tmp_path, monkeypatch):
    from marl.networks import StyleActorCritic

    asked: list[bool] = []
    act = StyleActorCritic.act

    def recording(self, *args, deterministic=False, **kwargs):
        asked.append(deterministic)
        return act(self, *args, deterministic=deterministic, **kwargs)

    monkeypatch.setattr(StyleActorCritic, "act", recording)
    run = tmp_path / "greedy"
    assert main(["imitate", *SMALL, "--run-dir", str(run), "--rounds", "2", "--episodes", "1", "--epochs", "1",
                 "--beta", "0", "--acting", "greedy"]) == 0
    assert asked and all(asked)  # round 1 drives by the copy's most likely actions
    assert load_file(run)["meta"]["acting"] == "greedy"
    assert load_inference_policy(run).acting == "greedy"
    with pytest.raises(ValueError, match="acting must be one of sample, greedy, got 'bold'"):
        ImitationConfig(acting="bold").validate()


def load_inference_policy_from(job: Imitation):
    """The untrained network of an Imitation job, as a policy."""
    from marl.checkpoint import InferencePolicy

    return InferencePolicy(job.net, "highway", env_version=2)


def test_refusals_name_the_problem(tmp_path, scenario_without_teacher):
    with pytest.raises(ValueError, match="no scripted teacher.*highway, grf-single-player, grf-two-player, grf-5v5"):
        Imitation(TrainConfig.for_scenario(scenario_without_teacher), tmp_path / "a")
    with pytest.raises(ValueError, match="opponent must be 'agents' or 'builtin:<difficulty in"):
        ImitationConfig(opponent="builtin:2").validate()
    with pytest.raises(ValueError, match="grf-single-player always plays the built-in AI; give --opponent agents"):
        Imitation(TrainConfig.for_scenario("grf-single-player", env_version=1), tmp_path / "c",
                  ImitationConfig(opponent="builtin:0.05"))
    run = tmp_path / "b"
    assert main(["imitate", *SMALL, "--run-dir", str(run), "--rounds", "1", "--episodes", "1", "--epochs", "1"]) == 0
    with pytest.raises(ValueError, match="already holds a policy"):
        Imitation(TrainConfig.for_scenario("highway", env_version=2), run)
    with pytest.raises(ValueError, match="beta"):
        ImitationConfig(beta=1.5).validate()
    with pytest.raises(ValueError, match="balance must lie in"):
        ImitationConfig(balance=1.5).validate()


@pytest.mark.parametrize("balance, expected", [(0.0, 0.1), (1.0, 0.5)])
def test_balance_lifts_a_rare_teacher_action_to_its_weighted_share(tmp_path, balance, expected):
    # One state, labelled FASTER 9 times in 10 and SLOWER once: the plain cross-entropy learns p(SLOWER) = 0.1,
    # balance 1 counts both actions' labels alike, so p(SLOWER) = 0.5.
    config = TrainConfig.for_scenario("highway", env_version=2)
    job = Imitation(config, tmp_path / "run", ImitationConfig(epochs=150, batch_size=200, learning_rate=1e-2,
                                                              balance=balance))
    try:
        arrays = job.adapter.reset(0, "agents", None)
        n = 200
        labels = np.where(np.arange(n) % 10 == 0, 4, 3)
        job._data = {"obs": [np.repeat(arrays.obs, n, 0)], "style": [np.repeat(arrays.style, n, 0)],
                     "mask": [np.repeat(arrays.mask, n, 0)], "state": [], "ids": [np.zeros(n, dtype=np.int64)],
                     "action": [labels],
                     "returns": [np.zeros((n, len(job.net.value_terms or [0])), dtype=np.float32)]}
        job._train()
        with torch.no_grad():
            logits, _ = job.net(torch.as_tensor(arrays.obs), torch.as_tensor(arrays.style),
                                torch.as_tensor(arrays.mask), torch.zeros(1, dtype=torch.long))
        probs = torch.softmax(logits, -1)[0]
    finally:
        job.close()
    assert float(probs[4]) == pytest.approx(expected, abs=0.05)
    assert float(probs[3] + probs[4]) > 0.97


def test_the_teacher_plays_as_a_policy_through_play_as_it_drives_the_env_directly(scenario_without_teacher):
    from envs.scenarios import get_scenario
    from marl.play import play
    from marl.policy import load_policy

    style = {"styles": {"ego": HIGHWAY_STYLE}}
    env = get_scenario("highway").make_env(2, vehicles_count=5)
    teacher = load_policy("teacher", "highway")
    assert teacher.env_version == 2
    result = play(env, teacher, seed=21, options=style)
    through_play = env.team_stats().as_dict()

    direct = get_scenario("highway").make_env(2, vehicles_count=5)
    direct.reset(seed=21, options=style)
    driver, steps = StyleDriver(), 0
    while direct.agents:
        direct.step({"ego": driver.act(direct)})
        steps += 1
    assert result.steps == steps and through_play == direct.team_stats().as_dict()
    assert through_play["average_speed_mps"] > 26.0  # Speed 1 on a light road: the driver's own drive
    with pytest.raises(ValueError, match="no scripted teacher"):
        load_policy("teacher", scenario_without_teacher)


HIGHWAY_STYLE = [1.0, 0.5, 0.5, 0.0, 0.0, 0.0]  # Speed 1, the rest neutral


def test_imitate_plays_the_single_player_drill_with_its_scripted_footballer(tmp_path):
    """One DAgger round on the real football engine: the teacher's drills are recorded with their goals,
    and the written policy loads for the scenario's env version."""
    run = tmp_path / "football"
    assert main(["imitate", "--scenario", "grf-single-player", "--env_version", "1", "--critic.per_term", "true",
                 "--network.hidden", "32", "--seed", "4", "--run-dir", str(run), "--rounds", "1", "--episodes", "2",
                 "--epochs", "1"]) == 0
    line = json.loads((run / "imitation.jsonl").read_text())
    assert line["episodes"] == 2 and line["crashed"] is None and line["goals"] >= 0.0
    assert line["states"] == line["steps"] > 0
    assert load_inference_policy(run).env_version == 1


def test_imitate_labels_both_players_of_the_two_player_drill(tmp_path):
    """DAgger with the two-player teacher: each agent's states are labelled with the team teacher's action for
    it, under its own agent id, and the written policy loads for the scenario."""
    run = tmp_path / "two"
    assert main(["imitate", "--scenario", "grf-two-player", "--env_version", "1", "--critic.per_term", "true",
                 "--network.hidden", "32", "--seed", "1", "--run-dir", str(run), "--rounds", "1", "--episodes", "1",
                 "--epochs", "1"]) == 0
    line = json.loads((run / "imitation.jsonl").read_text())
    assert line["states"] == 2 * line["steps"] > 0  # both agents play every step of the drill
    assert load_inference_policy(run).env_version == 1


@pytest.mark.parametrize("opponent, agents", [("agents", 8), ("builtin:0.05", 4)])
def test_imitate_labels_the_5v5_teams_in_self_play_or_against_the_builtin_ai(tmp_path, monkeypatch, opponent, agents):
    """DAgger with the 5v5 teacher, in 100-step matches: in self-play both teams' 8 agents are labelled (each team
    by the teacher from its own side), against the built-in AI team_0's 4."""
    import dataclasses

    from envs.football.scenarios import FIVE_V_FIVE_V1, episode_plan

    monkeypatch.setattr(episode_plan(FIVE_V_FIVE_V1), "scenario", dataclasses.replace(FIVE_V_FIVE_V1, game_duration=100))
    config = TrainConfig.for_scenario("grf-5v5", env_version=1, seed=2, **{"critic.per_term": True,
                                                                             "network.hidden": 16})
    job = Imitation(config, tmp_path / "five", ImitationConfig(rounds=1, episodes=1, epochs=1, opponent=opponent))
    try:
        line = job.run()[0]
        ids = np.concatenate(job._data["ids"])
    finally:
        job.close()
    assert line["steps"] == 100 and line["states"] == agents * 100
    assert sorted(np.unique(ids, return_counts=True)[1].tolist()) == [100 * agents // 4] * 4  # ids 0-3, each team's
    assert load_inference_policy(tmp_path / "five").env_version == 1


def test_a_scalar_critic_learns_one_return_column_per_state(tmp_path):
    # Without the per-term critic each state's return is one value, as the scalar value head predicts.
    config = TrainConfig.for_scenario("highway", env_version=2, seed=3, **{"styles.traffic_vehicles": 5,
                                                                             "network.hidden": 16})
    job = Imitation(config, tmp_path / "scalar", ImitationConfig(rounds=1, episodes=1, epochs=1))
    try:
        job.run()
        returns = np.concatenate(job._data["returns"])
        assert returns.shape == (job.history[0]["states"], 1)
        assert np.isfinite(job.history[0]["value_loss"])
    finally:
        job.close()


def test_a_teacher_variant_is_named_by_its_settings_in_every_process(monkeypatch):
    """``$LCMSP_TEACHER_SETTINGS`` (or ``settings``) changes the teacher's settings dataclass, nested ones from
    their defaults; unknown names and bad JSON are one sentence each, and a study's header names the variant."""
    from lcmsp.evaluation.episodes import RunConfig
    from lcmsp.evaluation.studies import StudyConfig
    from marl.imitation import TEACHER_SETTINGS_ENV, load_teacher

    assert load_teacher("grf-two-player").settings.pass_pressure == 0.0
    monkeypatch.setenv(TEACHER_SETTINGS_ENV, '{"pass_pressure": 0.25, "pass_range": [0.1, 0.3], '
                                             '"player": {"sprint_share": 0.5}}')
    team = load_teacher("grf-two-player")
    assert team.settings.pass_pressure == 0.25 and team.settings.pass_range == (0.1, 0.3)
    assert team.settings.player.sprint_share == 0.5 and team.settings.pass_every == 8  # the rest as before
    header = StudyConfig(study="combinations", scenario="grf-two-player", run=RunConfig(policy="teacher")).to_json()
    assert header["teacher_settings"] == ('{"pass_pressure": 0.25, "pass_range": [0.1, 0.3], '
                                          '"player": {"sprint_share": 0.5}}')
    assert load_teacher("grf-two-player", {"pass_every": 3}).settings.pass_pressure == 0.0  # given wins
    squad = load_teacher("grf-5v5", {"pass_every": [140, 12], "player": {"sprint_share": 0.5}}).settings
    assert squad.pass_every == (140, 12) and squad.player.clearance_weight == 0.3  # the squad's own player default
    monkeypatch.setenv(TEACHER_SETTINGS_ENV, '{"pass_presure": 0.25}')
    with pytest.raises(ValueError, match="TeamSettings has no setting pass_presure; its settings: pass_every, "):
        load_teacher("grf-two-player")
    monkeypatch.setenv(TEACHER_SETTINGS_ENV, "pass_pressure=0.25")
    with pytest.raises(ValueError, match="LCMSP_TEACHER_SETTINGS is not JSON"):
        load_teacher("highway")
