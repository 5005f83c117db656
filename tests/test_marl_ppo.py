"""GAE, the dual-clip loss and masked sampling against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from marl.config import NetworkConfig, PPOConfig
from marl.networks import StyleActorCritic
from marl.ppo import Batch, dual_clip_objective, gae, ppo_loss, ppo_update, make_optimizer


def test_gae_matches_hand_computation():
    rewards = np.array([[1.0], [0.0], [2.0]])
    values = np.array([[0.5], [0.4], [0.3]])
    dones = np.array([[False], [True], [False]])
    advantages, returns = gae(rewards, values, dones, np.array([0.2]), gamma=0.9, lam=0.8)
    # t=2: 2 + 0.9*0.2 - 0.3 = 1.88; t=1 ends its episode: 0 - 0.4 = -0.4;
    # t=0: (1 + 0.9*0.4 - 0.5) + 0.9*0.8*(-0.4) = 0.572
    assert advantages[:, 0] == pytest.approx([0.572, -0.4, 1.88], abs=1e-6)
    assert returns[:, 0] == pytest.approx([1.072, 0.0, 2.18], abs=1e-6)


def test_gae_columns_are_independent():
    rewards = np.array([[1.0, 0.0], [1.0, 0.0]])
    values = np.zeros((2, 2))
    dones = np.zeros((2, 2), dtype=bool)
    advantages, _ = gae(rewards, values, dones, np.zeros(2), gamma=0.5, lam=1.0)
    assert advantages[:, 1] == pytest.approx([0.0, 0.0])
    assert advantages[:, 0] == pytest.approx([1.5, 1.0])


def test_dual_clip_objective_on_hand_made_ratios():
    ratio = torch.tensor([0.5, 1.5, 5.0, 5.0, 0.5])
    advantages = torch.tensor([1.0, 1.0, -1.0, 1.0, -1.0])
    objective = dual_clip_objective(ratio, advantages, clip=0.2, dual_clip=3.0)
    # min(rA, clip(r)A) = 0.5, 1.2, -5, 1.2, -0.8; negative advantages are floored at 3A = -3.
    assert objective.tolist() == pytest.approx([0.5, 1.2, -3.0, 1.2, -0.8])


def _net(obs_dim=6, style_dim=3, n_actions=5, n_ids=2, state_dim=4):
    torch.manual_seed(0)
    return StyleActorCritic(obs_dim, style_dim, n_actions, n_ids, state_dim, NetworkConfig(hidden=16, style_hidden=8))


def _batch(net, size=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    obs, style = torch.randn(size, net.obs_dim, generator=g), torch.rand(size, net.style_dim, generator=g)
    mask = torch.rand(size, net.n_actions, generator=g) > 0.3
    mask[:, 0] = True
    ids, state = torch.randint(0, net.n_ids, (size,), generator=g), torch.randn(size, 4, generator=g)
    actions, log_probs, values = net.act(obs, style, mask, ids, state, generator=g)
    advantages = torch.randn(size, 1, generator=g)
    return Batch(obs, style, mask, ids, actions, log_probs, values, advantages, values + advantages, state)


def test_loss_at_the_old_policy_is_minus_mean_advantage_plus_value_and_entropy_terms():
    net = _net()
    batch = _batch(net)
    config = PPOConfig(normalize_advantages=False, value_coef=0.5, entropy_coef=0.01)
    loss, stats = ppo_loss(net, batch, config)
    logits, values = net(batch.obs, batch.style, batch.mask, batch.agent_ids, batch.state)
    probs = torch.softmax(logits, -1)
    entropy = -(probs * torch.log_softmax(logits, -1)).sum(-1).mean()
    expected_value = ((values[:, 0] - batch.returns[:, 0]) ** 2).mean()
    assert stats.policy_loss == pytest.approx(-float(batch.advantages.mean()), abs=1e-5)
    assert stats.value_loss == pytest.approx(float(expected_value), abs=1e-5)
    assert float(loss) == pytest.approx(stats.policy_loss + 0.5 * float(expected_value) - 0.01 * float(entropy), abs=1e-5)
    assert stats.clip_fraction == 0.0


def test_masked_actions_have_zero_probability_and_are_never_sampled():
    net = _net()
    g = torch.Generator().manual_seed(1)
    size = 4000
    obs, style = torch.randn(size, 6, generator=g), torch.rand(size, 3, generator=g)
    mask = torch.rand(size, 5, generator=g) > 0.5
    mask[torch.arange(size), torch.randint(0, 5, (size,), generator=g)] = True
    ids, state = torch.randint(0, 2, (size,), generator=g), torch.randn(size, 4, generator=g)
    actions, _, _ = net.act(obs, style, mask, ids, state, generator=g)
    assert mask[torch.arange(size), actions].all()
    logits, _ = net(obs, style, mask, ids, state)
    assert torch.softmax(logits, -1)[~mask].max() == 0.0
    greedy, _, _ = net.act(obs, style, mask, ids, state, deterministic=True)
    assert mask[torch.arange(size), greedy].all()


def test_update_raises_the_probability_of_positive_advantage_actions():
    net = _net()
    batch = _batch(net, size=256)
    batch.advantages = torch.where(batch.actions == 1, 1.0, -1.0)[:, None]
    before = torch.log_softmax(net(batch.obs, batch.style, batch.mask, batch.agent_ids, batch.state)[0], -1)[:, 1]
    config = PPOConfig(learning_rate=1e-2, epochs=4, num_minibatches=2, entropy_coef=0.0)
    ppo_update(net, make_optimizer(net, config), batch, config, torch.Generator().manual_seed(0))
    after = torch.log_softmax(net(batch.obs, batch.style, batch.mask, batch.agent_ids, batch.state)[0], -1)[:, 1]
    legal = batch.mask[:, 1]
    assert (after[legal] - before[legal]).mean() > 0.05


def _batch_at_ratios(net, ratios, advantages, value_errors):
    """Four transitions whose new/old probability ratios and value errors are the given numbers."""
    size = len(ratios)
    g = torch.Generator().manual_seed(3)
    obs, style = torch.randn(size, net.obs_dim, generator=g), torch.rand(size, net.style_dim, generator=g)
    mask = torch.ones(size, net.n_actions, dtype=torch.bool)
    ids, state = torch.arange(size) % net.n_ids, torch.randn(size, 4, generator=g)
    actions = torch.arange(size) % net.n_actions
    with torch.no_grad():
        logits, values = net(obs, style, mask, ids, state)
    log_probs = torch.distributions.Categorical(logits=logits).log_prob(actions)
    old_log_probs = log_probs - torch.log(torch.tensor(ratios))
    returns = values + torch.tensor(value_errors)[:, None]  # one value column: a scalar critic
    batch = Batch(obs, style, mask, ids, actions, old_log_probs, values, torch.tensor(advantages)[:, None], returns, state)
    entropy = float(torch.distributions.Categorical(logits=logits).entropy().mean())
    return batch, entropy


# Ratios inside and outside the clip (eps = 0.2) and past the dual clip (c = 3).
RATIOS = [0.5, 1.1, 1.5, 5.0]
# (r - 1) - log r, by hand: 0.5 + ln 0.5, 0.1 - ln 1.1, 0.5 - ln 1.5, 4 - ln 5
KL = (0.193147 + 0.004690 + 0.094535 + 2.390562) / 4


def test_ppo_loss_away_from_ratio_one_matches_hand_values():
    net = _net()
    batch, entropy = _batch_at_ratios(net, RATIOS, [1.0, -1.0, 1.0, -1.0], [1.0, -2.0, 0.0, 3.0])
    config = PPOConfig(normalize_advantages=False, clip=0.2, dual_clip=3.0, value_coef=0.5, entropy_coef=0.01)
    loss, stats = ppo_loss(net, batch, config)
    # Objectives: min(0.5, 0.8) = 0.5; -1.1 (inside the clip); min(1.5, 1.2) = 1.2; max(min(-5, -1.2), -3) = -3.
    assert stats.policy_loss == pytest.approx(-(0.5 - 1.1 + 1.2 - 3.0) / 4, abs=1e-5)
    assert stats.value_loss == pytest.approx((1 + 4 + 0 + 9) / 4, abs=1e-5)
    assert stats.entropy == pytest.approx(entropy, abs=1e-5)
    assert float(loss) == pytest.approx(0.6 + 0.5 * 3.5 - 0.01 * entropy, abs=1e-5)
    assert stats.clip_fraction == pytest.approx(0.75)  # 0.5, 1.5 and 5 lie outside [0.8, 1.2]
    assert stats.dual_clip_fraction == pytest.approx(0.25)  # only r = 5 with A < 0 is floored at 3 A
    assert stats.approx_kl == pytest.approx(KL, abs=1e-5)


def test_ppo_loss_clip_is_wired_to_the_config():
    net = _net()
    batch, _ = _batch_at_ratios(net, [1.15, 0.85, 1.15, 0.85], [1.0, 1.0, -1.0, -1.0], [0.0] * 4)
    wide = ppo_loss(net, batch, PPOConfig(normalize_advantages=False, clip=0.2))[1]
    narrow = ppo_loss(net, batch, PPOConfig(normalize_advantages=False, clip=0.1))[1]
    # eps = 0.2 clips nothing: 1.15 + 0.85 - 1.15 - 0.85 = 0.
    assert wide.policy_loss == pytest.approx(0.0, abs=1e-5) and wide.clip_fraction == 0.0
    # eps = 0.1: min(1.15, 1.1) = 1.1; 0.85; min(-1.15, -1.1) = -1.15; min(-0.85, -0.9) = -0.9.
    assert narrow.policy_loss == pytest.approx(-(1.1 + 0.85 - 1.15 - 0.9) / 4, abs=1e-5)
    assert narrow.clip_fraction == 1.0
    # A dual clip of c = 1 floors the objective of negative advantages at -1: -1.15 becomes -1.
    floored = ppo_loss(net, batch, PPOConfig(normalize_advantages=False, clip=0.1, dual_clip=1.0))[1]
    assert floored.policy_loss == pytest.approx(-(1.1 + 0.85 - 1.0 - 0.9) / 4, abs=1e-5)
    assert floored.dual_clip_fraction == 0.25


def test_ppo_loss_normalises_advantages_per_minibatch():
    net = _net()
    # Mean 1, standard deviation (n - 1 in the denominator) sqrt(4/3): normalised to +-0.866.
    batch, _ = _batch_at_ratios(net, RATIOS, [2.0, 0.0, 2.0, 0.0], [0.0] * 4)
    normalised = ppo_loss(net, batch, PPOConfig(normalize_advantages=True))[1]
    raw = ppo_loss(net, batch, PPOConfig(normalize_advantages=False))[1]
    assert normalised.policy_loss == pytest.approx(0.6 / math.sqrt(4 / 3), abs=1e-5)
    # Unnormalised: min(1, 1.6) = 1; 0; min(3, 2.4) = 2.4; 0.
    assert raw.policy_loss == pytest.approx(-(1.0 + 2.4) / 4, abs=1e-5)


def test_clipped_samples_give_no_policy_gradient():
    net = _net()
    # r = 1.5 with A > 0 and r = 0.5 with A < 0 are clipped: their objective is constant in the policy.
    batch, _ = _batch_at_ratios(net, [1.5, 0.5, 1.05, 1.05], [1.0, -1.0, 1.0, -1.0], [0.0] * 4)
    config = PPOConfig(normalize_advantages=False, value_coef=0.0, entropy_coef=0.0)
    grads = []
    for row in range(4):
        net.zero_grad()
        ppo_loss(net, batch.select(torch.tensor([row])), config)[0].backward()
        grads.append(sum(float(p.grad.abs().sum()) for p in net.policy_head.parameters()))
    assert grads[0] == 0.0 and grads[1] == 0.0
    assert grads[2] > 0.0 and grads[3] > 0.0
