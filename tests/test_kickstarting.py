"""Kickstarting: the teacher's cross-entropy in the PPO loss, its schedule, and the labels the workers collect."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from envs.highway import HighwayStyleEnv
from envs.highway.driver import StyleDriver
from marl.checkpoint import network_meta
from marl.config import NetworkConfig, PPOConfig, TrainConfig
from marl.envgroup import SELF, EnvGroup, episode_seed
from marl.networks import StyleActorCritic
from marl.ppo import Batch, make_optimizer, ppo_loss, ppo_update, teacher_label_weights
from marl.trainer import Trainer


def _net(n_actions: int = 3) -> StyleActorCritic:
    torch.manual_seed(0)
    return StyleActorCritic(2, 1, n_actions, 1, None, NetworkConfig(hidden=8, style_hidden=4))


def _batch(net: StyleActorCritic, teacher: list[int], mask: torch.Tensor | None = None) -> Batch:
    size = len(teacher)
    g = torch.Generator().manual_seed(5)
    obs, style = torch.randn(size, 2, generator=g), torch.rand(size, 1, generator=g)
    mask = torch.ones(size, net.n_actions, dtype=torch.bool) if mask is None else mask
    ids = torch.zeros(size, dtype=torch.long)
    actions, log_probs, values = net.act(obs, style, mask, ids, None, generator=g)
    zeros = torch.zeros(size, 1)
    return Batch(obs, style, mask, ids, actions, log_probs, values, zeros, values, None, torch.tensor(teacher))


def test_the_teacher_term_is_the_cross_entropy_on_its_actions_and_skips_a_masked_one():
    net = _net()
    mask = torch.ones(4, 3, dtype=torch.bool)
    mask[3, 2] = False  # the teacher's action in the last row is masked: it teaches nothing
    batch = _batch(net, [0, 2, 1, 2], mask)
    with torch.no_grad():
        logits, _ = net(batch.obs, batch.style, batch.mask, batch.agent_ids)
    rows = logits[:3].tolist()
    # -log softmax by hand, over the three rows whose teacher action is allowed.
    expected = -sum(row[a] - math.log(sum(math.exp(x) for x in row)) for row, a in zip(rows, [0, 2, 1])) / 3
    without, stats_without = ppo_loss(net, batch, PPOConfig(normalize_advantages=False, entropy_coef=0.0))
    weighted, stats = ppo_loss(net, batch, PPOConfig(normalize_advantages=False, entropy_coef=0.0, teacher_coef=0.7))
    assert stats.teacher_loss == pytest.approx(expected, abs=1e-5)
    assert float(weighted.detach()) - float(without.detach()) == pytest.approx(0.7 * expected, abs=1e-5)
    assert stats_without.teacher_loss == pytest.approx(expected, abs=1e-5), "measured even at weight 0"
    greedy = logits.argmax(-1).tolist()
    assert stats.teacher_agreement == pytest.approx(np.mean([g == a for g, a in zip(greedy, [0, 2, 1, 2])]))


def test_balance_weighs_each_teacher_action_by_its_share_to_a_negative_power():
    net = _net()
    batch = _batch(net, [0, 0, 0, 1])
    with torch.no_grad():
        logits, _ = net(batch.obs, batch.style, batch.mask, batch.agent_ids)
    nll = [-(row[a] - math.log(sum(math.exp(x) for x in row))) for row, a in zip(logits.tolist(), [0, 0, 0, 1])]
    weights = teacher_label_weights(batch, 3, 1.0)
    assert weights.tolist() == pytest.approx([1 / 0.75, 4.0, 0.0])  # shares 3/4 and 1/4; action 2 never taught
    _, stats = ppo_loss(net, batch, PPOConfig(teacher_coef=1.0), label_weights=weights)
    # Action 0's three states and action 1's one count alike: (4/3 (l0 + l1 + l2) + 4 l3) / (4 + 4).
    assert stats.teacher_loss == pytest.approx((4 / 3 * sum(nll[:3]) + 4 * nll[3]) / 8, abs=1e-5)
    half = teacher_label_weights(batch, 3, 0.5)
    assert half.tolist() == pytest.approx([0.75 ** -0.5, 2.0, 0.0])
    assert teacher_label_weights(batch, 3, 0.0) is None


def test_updates_on_the_teacher_term_alone_bring_the_policy_to_the_teachers_actions():
    net = _net()
    batch = _batch(net, [0] * 64)
    batch.teacher_actions = torch.where(batch.obs[:, 0] > 0, 0, 2)  # a rule the network can learn
    config = PPOConfig(learning_rate=1e-2, epochs=50, num_minibatches=1, entropy_coef=0.0, teacher_coef=1.0)
    before = ppo_loss(net, batch, config)[1].teacher_agreement
    ppo_update(net, make_optimizer(net, config), batch, config, torch.Generator().manual_seed(0))
    after = ppo_loss(net, batch, config)[1]
    assert before < 0.6
    assert after.teacher_agreement > 0.9


def test_the_teacher_weight_follows_its_linear_schedule():
    config = TrainConfig.for_scenario("highway")
    config.ppo.teacher_coef, config.ppo.teacher_coef_final, config.ppo.teacher_anneal_updates = 1.0, 0.2, 100
    assert [config.teacher_coef_at(u) for u in (0, 50, 100, 400)] == pytest.approx([1.0, 0.6, 0.2, 0.2])
    assert config.uses_teacher
    config.ppo.teacher_anneal_updates = 0
    assert config.teacher_coef_at(400) == 1.0
    assert not TrainConfig.for_scenario("highway").uses_teacher


def test_a_teacher_weight_is_refused_where_the_scenario_has_no_teacher(scenario_without_teacher):
    config = TrainConfig.for_scenario(scenario_without_teacher)
    config.ppo.teacher_coef = 0.5
    with pytest.raises(ValueError, match="grf-run-to-score's scripted teacher.*grf-two-player, grf-5v5"):
        config.validate()
    config = TrainConfig.for_scenario("highway")
    config.ppo.teacher_coef = -1.0
    with pytest.raises(ValueError, match="must be 0 or more"):
        config.validate()
    config.ppo.teacher_coef, config.ppo.teacher_balance = 1.0, 2.0
    with pytest.raises(ValueError, match="teacher_balance must lie in"):
        config.validate()


def test_each_collected_step_carries_the_drivers_action_at_that_state():
    group = EnvGroup("highway", 1, {"duration_s": 3.0, "teacher": True}, run_seed=3)
    try:
        torch.manual_seed(0)
        probe = group.adapters[0]
        net = StyleActorCritic(probe.obs_dim, probe.style_dim, probe.n_actions, 1, None,
                               NetworkConfig(hidden=16, style_hidden=8))
        group.start(0, 0, [SELF], [SELF])
        part = group.collect(network_meta(net, "highway", net.config, None), 0, net.state_dict(), {}, 20, 0.9, 0.95,
                             4, [[]])
    finally:
        group.close()
    actions, labels = part.arrays["actions"], part.arrays["teacher_actions"]
    steps = part.episodes[0][1].steps if part.episodes else len(actions)
    # Replay the episode with the policy's actions; a fresh driver, asked at every state, gives the same labels.
    env, driver = HighwayStyleEnv(duration_s=3.0), StyleDriver()
    env.reset(seed=episode_seed(3, 0, 0, 0))
    expected = []
    for action in actions[:steps]:
        expected.append(driver.act(env))
        env.step(int(action))
    env.close()
    assert labels[:steps].tolist() == expected
    assert (labels[:steps] != actions[:steps]).any(), "the labels should be the driver's, not the policy's actions"


@pytest.mark.parametrize("scenario, opponent, steps, ids", [
    ("grf-two-player", SELF, 24, [0, 1]),  # both agents of our team
    ("grf-5v5", SELF, 12, [0, 1, 2, 3] * 2),  # self-play: both teams learn, each labelled from its own side
    ("grf-5v5", "builtin:0.05", 12, [0, 1, 2, 3]),  # against the built-in AI: team_0's four
], ids=["two-player", "5v5-self-play", "5v5-builtin"])
def test_each_learner_step_carries_the_team_teachers_action_for_it(scenario, opponent, steps, ids):
    group = EnvGroup(scenario, 1, {"env_version": 1, "teacher": True}, run_seed=2)
    try:
        torch.manual_seed(0)
        probe = group.adapters[0]
        net = StyleActorCritic(probe.obs_dim, probe.style_dim, probe.n_actions, probe.n_ids, probe.state_dim,
                               NetworkConfig(hidden=16, style_hidden=8))
        group.start(0, 0, [opponent], [opponent])
        part = group.collect(network_meta(net, scenario, net.config, probe.state_dim), 0, net.state_dict(),
                             {}, steps, 0.99, 0.95, 4, [[]])
    finally:
        group.close()
    labels, masks, agent_ids = part.arrays["teacher_actions"], part.arrays["mask"], part.arrays["agent_ids"]
    assert sorted(agent_ids.tolist()) == sorted(ids * steps)  # one label per learner agent and step
    assert masks[np.arange(len(labels)), labels].all()  # each a legal action for its own agent
    assert (labels != part.arrays["actions"]).any()


def test_a_kickstarted_run_weighs_the_teachers_loss_by_its_schedule(tmp_path):
    config = TrainConfig.for_scenario("highway")
    config.updates, config.torch_threads = 3, 1
    config.rollout.num_workers, config.rollout.envs_per_worker = 0, 1
    config.rollout.batch_size, config.rollout.trajectory_length = 64, 64
    config.network = NetworkConfig(hidden=16, style_hidden=8)
    config.ppo.entropy_coef = 0.0
    config.ppo.teacher_coef, config.ppo.teacher_coef_final, config.ppo.teacher_anneal_updates = 2.0, 0.0, 2
    trainer = Trainer(config, tmp_path / "run", env_kwargs={"duration_s": 4.0}, tensorboard=False)
    try:
        trainer.run(progress=False)
    finally:
        trainer.close()
    lines = [json.loads(line)["loss"] for line in (tmp_path / "run" / "progress.jsonl").read_text().splitlines()]
    assert len(lines) == 3
    for weight, loss in zip([2.0, 1.0, 0.0], lines):
        assert loss["teacher_loss"] > 0.5  # measured at every update, weighted or not
        rest = loss["loss"] - loss["policy_loss"] - config.ppo.value_coef * loss["value_loss"]
        assert rest == pytest.approx(weight * loss["teacher_loss"], abs=1e-4)
