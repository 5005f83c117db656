"""A short training run that measurably improves (slow: about a minute on 2 cores)."""

from __future__ import annotations

import numpy as np
import pytest

from envs.highway import HighwayStyleEnv
from marl.checkpoint import InferencePolicy, load_inference_policy
from marl.config import TrainConfig
from marl.trainer import Trainer

# Faster-adapting settings than Table 6 so that a minute of training shows: Adam's beta1 0.9,
# four passes over each batch, a short horizon and a small network.
QUICK = {
    "rollout.num_workers": 2, "rollout.envs_per_worker": 2, "rollout.batch_size": 1024,
    "rollout.trajectory_length": 64, "ppo.learning_rate": 3e-4, "ppo.adam_beta1": 0.9, "ppo.epochs": 4,
    "ppo.gamma": 0.95, "ppo.entropy_coef": 0.01, "network.hidden": 64, "network.style_hidden": 32,
}


def _mean_return(policy: InferencePolicy, episodes: int = 8, steps: int = 100) -> float:
    env = HighwayStyleEnv()
    totals = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=10_000 + episode)
        total = 0.0
        for _ in range(steps):
            obs, reward, terminated, truncated, _ = env.step(policy.act({"ego": obs})["ego"])
            total += reward
            if terminated or truncated:
                break
        totals.append(total)
    env.close()
    return float(np.mean(totals))


@pytest.mark.slow
def test_short_highway_training_improves_the_return(tmp_path):
    config = TrainConfig.for_scenario("highway", **QUICK, updates=UPDATES, checkpoint_every=UPDATES)
    trainer = Trainer(config, tmp_path, tensorboard=False)
    untrained = InferencePolicy(trainer.net.__class__(trainer.net.obs_dim, trainer.net.style_dim, trainer.net.n_actions,
                                                      trainer.net.n_ids, None, config.network), "highway", seed=0)
    untrained.net.load_state_dict(trainer.net.state_dict())
    try:
        history = trainer.run(progress=False)
    finally:
        trainer.close()
    trained = load_inference_policy(tmp_path, "highway")
    trained._generator.manual_seed(0)
    before, after = _mean_return(untrained), _mean_return(trained)
    assert after > before + MARGIN, (before, after)
    early = np.mean([h.mean_return for h in history[:3] if h.mean_return is not None])
    late = np.mean([h.mean_return for h in history[-3:] if h.mean_return is not None])
    assert late > early


UPDATES = 24
MARGIN = 5.0
