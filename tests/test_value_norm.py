"""PopArt value normalisation: statistics follow the returns, predictions survive their moves, checkpoints keep them."""

from __future__ import annotations

import pytest
import torch

from marl.checkpoint import load_inference_policy
from marl.config import NetworkConfig, PPOConfig, TrainConfig
from marl.networks import StyleActorCritic
from marl.ppo import Batch, ppo_loss
from marl.trainer import Trainer


def _net(value_norm=True, terms=("crash", "lane")):
    torch.manual_seed(0)
    return StyleActorCritic(10, 3, 5, 1, None, NetworkConfig(hidden=16, style_hidden=8, value_norm=value_norm), terms)


def _inputs(n=32):
    g = torch.Generator().manual_seed(1)
    return (torch.randn(n, 10, generator=g), torch.rand(n, 3, generator=g), torch.ones(n, 5, dtype=torch.bool),
            torch.zeros(n, dtype=torch.long))


def test_moving_the_statistics_keeps_every_prediction():
    net = _net()
    inputs = _inputs()
    before = net(*inputs)[1]
    returns = torch.stack([torch.randn(64) * 80 - 40, torch.randn(64) * 0.2 + 1], -1)
    net.update_value_norm(returns)
    assert torch.allclose(net(*inputs)[1], before, atol=1e-4)
    # The first batch sets the statistics exactly (the moving averages are debiased).
    assert torch.allclose(net.value_loc, returns.mean(0), atol=1e-4)
    assert torch.allclose(net.value_scale, returns.std(0, unbiased=False), rtol=1e-4)


def test_the_value_loss_weighs_a_large_and_a_small_term_alike():
    net = _net()
    obs, style, mask, ids = _inputs(64)
    with torch.no_grad():
        values = net(obs, style, mask, ids)[1]
    # Each term misses its prediction by one standard deviation of its own returns.
    spread = torch.tensor([80.0, 0.2])
    returns = values + spread * torch.where(torch.arange(64)[:, None] % 2 == 0, 1.0, -1.0)
    net.update_value_norm(returns)
    batch = Batch(obs=obs, style=style, mask=mask, agent_ids=ids, actions=torch.zeros(64, dtype=torch.long),
                  old_log_probs=torch.full((64,), -1.6), advantages=torch.zeros(64, 2), returns=returns,
                  old_values=values, state=None)
    _, stats = ppo_loss(net, batch, PPOConfig())
    assert stats.value_loss == pytest.approx(2.0, rel=0.05)  # about 1 per term, where raw errors would give 6,400


def test_a_network_without_value_norm_refuses_the_update_and_has_no_buffers():
    net = _net(value_norm=False)
    assert not any(name.startswith("value_") for name, _ in net.named_buffers())
    with pytest.raises(RuntimeError, match="no value normalisation"):
        net.update_value_norm(torch.zeros(4, 2))


def test_a_trained_run_saves_the_statistics_with_the_policy(tmp_path):
    config = TrainConfig.for_scenario("highway", **{
        "updates": 2, "checkpoint_every": 2, "rollout.num_workers": 0, "rollout.envs_per_worker": 1,
        "rollout.batch_size": 64, "rollout.trajectory_length": 32, "network.hidden": 16, "network.style_hidden": 8,
        "network.value_norm": True, "critic.per_term": True, "env_version": 1})
    trainer = Trainer(config, tmp_path / "run", tensorboard=False)
    try:
        trainer.run(progress=False)
    finally:
        trainer.close()
    assert float(trainer.net.value_scale.max()) > 1.0  # the crash term's returns spread far more than 1
    policy = load_inference_policy(str(tmp_path / "run"), "highway")
    assert policy.net.value_norm
    assert torch.equal(policy.net.value_scale, trainer.net.value_scale)
    assert torch.equal(policy.net.value_loc, trainer.net.value_loc)
