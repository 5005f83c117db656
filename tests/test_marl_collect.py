"""The collector's time-limit bootstrap on the real highway env, against a replay of the same episode."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from envs.highway import HighwayStyleEnv
from marl.checkpoint import network_meta
from marl.config import NetworkConfig
from marl.networks import StyleActorCritic
from marl.envgroup import SELF, EnvGroup, episode_seed

GAMMA = 0.9
STEPS = 5  # duration_s 0.5 at 10 Hz: the episode is cut after 5 steps


def test_a_time_limit_cut_is_bootstrapped_from_the_final_observation():
    group = EnvGroup("highway", 1, {"duration_s": 0.5}, run_seed=7)
    try:
        torch.manual_seed(0)
        probe = group.adapters[0]
        net = StyleActorCritic(probe.obs_dim, probe.style_dim, probe.n_actions, 1, None,
                               NetworkConfig(hidden=16, style_hidden=8))
        group.start(0, 0, [SELF], [SELF])
        meta = network_meta(net, "highway", net.config, None)
        # lambda = 0: every return is the one-step target r_t + gamma * V(next), so each step can be checked alone.
        part = group.collect(meta, 0, net.state_dict(), {}, STEPS + 2, GAMMA, 0.0, 11, [[]])
    finally:
        group.close()
    actions = part.arrays["actions"]
    assert len(part.episodes) == 1 and part.episodes[0][1].steps == STEPS, "the episode should be cut by time"

    # Replay the same episode (same seed, same actions) in a fresh env to get the rewards and the final observation.
    env = HighwayStyleEnv(duration_s=0.5)
    observation, _ = env.reset(seed=episode_seed(7, 0, 0, 0))
    rewards, truncated = [], False
    for action in actions[:STEPS]:
        observation, reward, terminated, truncated, _ = env.step(int(action))
        rewards.append(reward)
        assert not terminated, "the replay crashed; the time limit was not what ended it"
    env.close()
    assert truncated
    obs = torch.as_tensor(np.asarray(observation, dtype=np.float32)[None])
    with torch.no_grad():
        _, final_value = net(obs[:, :net.obs_dim], obs[:, net.obs_dim:], torch.ones(1, net.n_actions, dtype=torch.bool),
                             torch.zeros(1, dtype=torch.long))
    cut = STEPS - 1
    expected = rewards[cut] + GAMMA * float(final_value)
    assert part.arrays["returns"][cut] == pytest.approx(expected, abs=1e-5)
    # Neither left unbootstrapped nor bootstrapped from the next episode's first observation.
    assert abs(part.arrays["returns"][cut] - rewards[cut]) > 1e-3
    next_first = part.arrays["old_values"][STEPS]
    assert abs(part.arrays["returns"][cut] - (rewards[cut] + GAMMA * next_first)) > 1e-4
    # Before the cut, the ordinary one-step targets from the next step's stored value.
    for t in range(cut):
        assert part.arrays["returns"][t] == pytest.approx(rewards[t] + GAMMA * part.arrays["old_values"][t + 1], abs=1e-5)
