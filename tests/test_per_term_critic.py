"""The per-term critic: GAE per reward term, the summed advantage, its loss, and a run that trains and resumes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from marl.config import NetworkConfig, PPOConfig, TrainConfig
from marl.networks import StyleActorCritic
from marl.ppo import Batch, advantage_shares, gae, policy_advantages, ppo_loss


def test_gae_per_term_by_hand_and_its_sum_is_the_scalar_gae_of_the_summed_stream():
    # Two terms over three steps of one env, gamma 0.5, lambda 1: advantages are discounted returns minus values.
    rewards = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 2.0]])  # (T, terms)
    values = np.array([[0.5, 0.2], [0.0, 0.4], [0.0, 1.0]])
    dones = np.zeros((3, 2), dtype=bool)
    last = np.array([0.0, 4.0])
    adv, ret = gae(rewards, values, dones, last, gamma=0.5, lam=1.0)
    # Term 0: return at t=0 is 1; term 1: 0.25 * 2 + 0.125 * 4 = 1.0 at t=0, 0.5 * 2 + 0.25 * 4 = 2 at t=1, 2 + 2 = 4 at t=2.
    assert adv[:, 0] == pytest.approx([1.0 - 0.5, 0.0, 0.0])
    assert adv[:, 1] == pytest.approx([1.0 - 0.2, 2.0 - 0.4, 4.0 - 1.0])
    assert ret[:, 1] == pytest.approx([1.0, 2.0, 4.0])
    scalar_adv, _ = gae(rewards.sum(1, keepdims=True), values.sum(1, keepdims=True), dones[:, :1],
                        last.sum(keepdims=True), gamma=0.5, lam=1.0)
    assert adv.sum(1) == pytest.approx(scalar_adv[:, 0])


def test_policy_advantage_is_the_standardised_sum_or_the_sum_of_standardised_terms():
    terms = torch.tensor([[1.0, 10.0], [3.0, -10.0], [5.0, 30.0]])
    summed = torch.tensor([11.0, -7.0, 35.0])
    by_sum = (summed - summed.mean()) / summed.std()
    assert policy_advantages(terms, True, "sum") == pytest.approx(by_sum.tolist(), abs=1e-5)
    # Per term: (1, 3, 5) -> (-1, 0, 1); (10, -10, 30) -> (-0.5, -1.5, 1.5)... written out: mean 10, std 20.
    assert policy_advantages(terms, True, "per_term") == pytest.approx([-1.0 + 0.0, 0.0 - 1.0, 1.0 + 1.0], abs=1e-5)
    assert policy_advantages(terms, False) == pytest.approx([11.0, -7.0, 35.0])
    one = torch.tensor([[2.0], [4.0], [6.0]])
    assert policy_advantages(one, True, "per_term") == pytest.approx(policy_advantages(one, True, "sum").tolist())
    assert policy_advantages(one, True) == pytest.approx([-1.0, 0.0, 1.0], abs=1e-5)
    with pytest.raises(ValueError, match="advantage_norm"):
        policy_advantages(terms, True, "max")


def test_power_norm_divides_each_term_by_its_spread_to_the_power_then_standardises_the_sum():
    terms = torch.tensor([[1.0, 10.0], [3.0, -10.0], [5.0, 30.0]])  # spreads 2 and 20
    spread = torch.tensor([2.0, 20.0])
    # p = 0 is "sum"; p = 1 is the sum of the terms divided by their spreads, standardised once.
    assert policy_advantages(terms, True, "power", spread, 0.0) == pytest.approx(
        policy_advantages(terms, True, "sum").tolist(), abs=1e-5)
    unit = terms[:, 0] / 2.0 + terms[:, 1] / 20.0  # (1, 0.5, 2.5)
    assert policy_advantages(terms, True, "power", spread, 1.0) == pytest.approx(
        ((unit - unit.mean()) / unit.std()).tolist(), abs=1e-5)
    # Without a batch spread it takes the minibatch's, which is these rows' own.
    assert policy_advantages(terms, True, "power", None, 0.5) == pytest.approx(
        policy_advantages(terms, True, "power", spread, 0.5).tolist(), abs=1e-5)


def test_under_power_a_near_silent_terms_noise_stays_small_where_per_term_lifts_it_to_a_full_unit():
    generator = torch.Generator().manual_seed(0)
    signal = torch.randn(4096, generator=generator)
    noise = 1e-4 * torch.randn(4096, generator=generator)  # a term whose reward never came, only critic error
    terms = torch.stack([signal, noise], 1)
    correlation = {norm: float(torch.corrcoef(torch.stack([policy_advantages(terms, True, norm), signal]))[0, 1])
                   for norm in ("per_term", "power")}
    assert correlation["per_term"] == pytest.approx(2 ** -0.5, abs=0.02)  # half its variance is the noise
    assert correlation["power"] > 0.999


def test_advantage_shares_split_the_policy_advantages_variance_as_the_norm_weighs_the_terms():
    generator = torch.Generator().manual_seed(1)
    small, large = torch.randn(20000, generator=generator), 10 * torch.randn(20000, generator=generator)
    terms = torch.stack([small, large], 1)
    by_norm = {norm: advantage_shares(terms, norm, 0.5) for norm in ("sum", "per_term", "power")}
    for shares in by_norm.values():
        assert float(shares.sum()) == pytest.approx(1.0, abs=1e-5)
    # Independent terms: variance shares go as spread ** (2 - 2p): 1:100 under sum, 1:10 under power 0.5, 1:1 per term.
    assert by_norm["sum"].tolist() == pytest.approx([1 / 101, 100 / 101], abs=0.01)
    assert by_norm["power"].tolist() == pytest.approx([1 / 11, 10 / 11], abs=0.01)
    assert by_norm["per_term"].tolist() == pytest.approx([0.5, 0.5], abs=0.01)
    # A term that works against another has a negative share.
    assert advantage_shares(torch.stack([large, -0.5 * large], 1), "sum")[1] < 0
    with pytest.raises(ValueError, match="advantage_norm"):
        advantage_shares(terms, "max")


def test_per_term_value_loss_sums_the_terms_squared_errors():
    torch.manual_seed(0)
    net = StyleActorCritic(4, 2, 3, 1, None, NetworkConfig(hidden=8, style_hidden=4), value_terms=("a", "b"))
    obs, style = torch.randn(5, 4), torch.rand(5, 2)
    mask, ids = torch.ones(5, 3, dtype=torch.bool), torch.zeros(5, dtype=torch.long)
    actions, log_probs, values = net.act(obs, style, mask, ids)
    assert values.shape == (5, 2)
    returns = values + torch.tensor([1.0, 2.0])  # errors of 1 and 2 on every row: 1 + 4 = 5
    batch = Batch(obs, style, mask, ids, actions, log_probs, values, torch.zeros(5, 2), returns)
    _, stats = ppo_loss(net, batch, PPOConfig(normalize_advantages=False))
    assert stats.value_loss == pytest.approx(5.0, abs=1e-5)


def test_a_per_term_highway_run_records_its_terms_trains_and_resumes(tmp_path):
    from envs.highway.rewards_v1 import TERMS
    from marl.checkpoint import load_file, load_inference_policy
    from marl.trainer import Trainer

    def config(updates):
        return TrainConfig.for_scenario(
            "highway", updates=updates, checkpoint_every=1, env_version=1,
            **{"critic.per_term": True, "rollout.num_workers": 0, "rollout.envs_per_worker": 2,
               "rollout.trajectory_length": 16, "rollout.batch_size": 64, "network.hidden": 16,
               "network.style_hidden": 8, "styles.eval_share": 0.5})

    trainer = Trainer(config(1), tmp_path, tensorboard=False)
    try:
        history = trainer.run(progress=False)
    finally:
        trainer.close()
    assert history[-1].loss.value_loss > 0
    saved = load_file(tmp_path / "checkpoint.pt")
    assert saved["meta"]["value_terms"] == list(TERMS)
    assert saved["meta"]["env_version"] == 1
    assert saved["config"]["critic"]["per_term"] is True
    record = json.loads((tmp_path / "progress.jsonl").read_text().splitlines()[-1])
    assert list(record["advantage_shares"]) == list(TERMS)
    assert sum(record["advantage_shares"].values()) == pytest.approx(1.0, abs=1e-4)
    policy = load_inference_policy(tmp_path)
    assert policy.env_version == 1 and policy.net.n_values == len(TERMS)
    resumed = Trainer(config(2), tmp_path, resume=True, tensorboard=False)
    try:
        assert resumed.net.value_terms == TERMS
        resumed.run(progress=False)
    finally:
        resumed.close()
    assert load_file(tmp_path / "checkpoint.pt")["update"] == 2


def test_a_checkpoint_from_before_per_term_critics_still_loads():
    from marl.checkpoint import load_inference_policy

    policy = load_inference_policy("checkpoints/highway-v0")
    assert policy.net.value_terms is None and policy.net.n_values == 1 and policy.env_version == 0


@pytest.mark.parametrize("overrides, message", [
    ({"critic.advantage_norm": "max"}, "critic.advantage_norm must be one of sum, per_term, power"),
    ({"critic.advantage_norm": "power", "critic.advantage_power": 1.5}, r"critic.advantage_power must lie in \[0, 1\]"),
])
def test_a_bad_advantage_norm_setting_is_refused_by_name(overrides, message):
    with pytest.raises(ValueError, match=message):
        TrainConfig.for_scenario("highway", updates=1, **overrides)
