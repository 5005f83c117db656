"""``init_from``: a new run starts from another run's weights, a per-term critic's values matched by term name."""

from __future__ import annotations

import pytest
import torch

from marl.checkpoint import CheckpointError, load_file, network_meta, save_policy, warm_start
from marl.config import NetworkConfig, TrainConfig
from marl.networks import StyleActorCritic

SMALL = NetworkConfig(hidden=8, style_hidden=4, value_norm=True)


def _net(terms, seed, network=SMALL):
    torch.manual_seed(seed)
    return StyleActorCritic(obs_dim=5, style_dim=3, n_actions=4, n_ids=1, state_dim=None, config=network,
                            value_terms=terms)


def _saved(tmp_path, net):
    with torch.no_grad():  # distinct value statistics per term, so that a row taken from the wrong term shows
        net.value_loc.copy_(torch.arange(net.n_values, dtype=torch.float32) + 10.0)
        net.value_scale.copy_(torch.arange(net.n_values, dtype=torch.float32) + 2.0)
        net.value_moments.copy_(torch.arange(3 * net.n_values, dtype=torch.float32).reshape(3, -1))
    save_policy(tmp_path / "policy.pt", net, network_meta(net, "highway", net.config, None, 1))
    return tmp_path


def test_shared_weights_are_copied_and_the_value_entries_follow_their_term_names(tmp_path):
    source = _net(("speed", "collision", "ttc"), seed=0)
    source_dir = _saved(tmp_path, source)
    target = _net(("collision", "lane", "speed"), seed=1)
    fresh_row = target.value_head[-1].weight[1].clone()
    fresh_loc = float(target.value_loc[1])

    terms = warm_start(target, source_dir, "highway")

    assert terms == {"copied": ["collision", "speed"], "fresh": ["lane"]}
    for name in ("obs_encoder.0.weight", "style_encoder.2.bias", "policy_head.2.weight", "value_head.0.weight"):
        assert torch.equal(target.state_dict()[name], source.state_dict()[name]), name
    last_source, last_target = source.value_head[-1], target.value_head[-1]
    assert torch.equal(last_target.weight[0], last_source.weight[1])  # collision: row 1 of the source
    assert torch.equal(last_target.weight[2], last_source.weight[0])  # speed: row 0
    assert torch.equal(last_target.bias[2], last_source.bias[0])
    assert torch.equal(last_target.weight[1], fresh_row)  # lane: the source has no such term
    assert target.value_loc.tolist() == [11.0, fresh_loc, 10.0]
    assert target.value_scale[[0, 2]].tolist() == [3.0, 2.0]
    assert target.value_moments[:, [0, 2]].tolist() == [[1.0, 0.0], [4.0, 3.0], [7.0, 6.0]]


def test_a_source_of_another_shape_or_scenario_is_refused_with_what_differs(tmp_path):
    _saved(tmp_path, _net(("speed",), seed=0))
    wider = _net(("speed",), seed=0, network=NetworkConfig(hidden=16, style_hidden=4, value_norm=True))
    with pytest.raises(CheckpointError, match=r"another network shape: network .*'hidden': 8"):
        warm_start(wider, tmp_path, "highway")
    scalar = _net(None, seed=0)
    with pytest.raises(CheckpointError, match="per-term critic on one side and a scalar one on the other"):
        warm_start(scalar, tmp_path, "highway")
    with pytest.raises(CheckpointError, match="holds a highway policy, not grf-single-player"):
        warm_start(_net(("speed",), seed=0), tmp_path, "grf-single-player")
    with pytest.raises(CheckpointError, match="no checkpoint at"):
        warm_start(_net(("speed",), seed=0), tmp_path / "missing", "highway")


def test_a_policy_saved_before_a_network_setting_existed_counts_as_its_default(tmp_path):
    # The shipped single-player policy's meta names no value_norm: it was built without PopArt.
    plain = NetworkConfig(hidden=8, style_hidden=4)
    source = _net(("speed",), seed=0, network=plain)
    meta = network_meta(source, "highway", plain, None, 1)
    del meta["network"]["value_norm"]
    save_policy(tmp_path / "policy.pt", source, meta)
    target = _net(("speed",), seed=1, network=plain)
    warm_start(target, tmp_path, "highway")
    assert torch.equal(target.state_dict()["obs_encoder.0.weight"], source.state_dict()["obs_encoder.0.weight"])
    with pytest.raises(CheckpointError, match="'value_norm': False"):
        warm_start(_net(("speed",), seed=1, network=NetworkConfig(hidden=8, style_hidden=4, value_norm=True)),
                   tmp_path, "highway")


def test_a_v2_football_run_starts_from_a_v1_run_and_its_resume_keeps_its_own_weights(tmp_path, capsys):
    from envs.football.rewards_v1 import TERMS_SINGLE_PLAYER_V1
    from envs.football.rewards_v2 import TERMS_SINGLE_PLAYER_V2
    from marl.trainer import Trainer

    def config(version, updates, **extra):
        return TrainConfig.for_scenario(
            "grf-single-player", updates=updates, checkpoint_every=1, env_version=version,
            **{"critic.per_term": True, "rollout.num_workers": 0, "rollout.envs_per_worker": 1,
               "rollout.trajectory_length": 16, "rollout.batch_size": 16, "network.hidden": 16,
               "network.style_hidden": 8, **extra})

    def run(trainer):
        try:
            trainer.run(progress=False)
        finally:
            trainer.close()

    run(Trainer(config(1, 1), tmp_path / "v1", tensorboard=False))
    v1 = load_file(tmp_path / "v1" / "policy.pt")["weights"]

    trainer = Trainer(config(2, 1, init_from=str(tmp_path / "v1")), tmp_path / "v2", tensorboard=False)
    start = {name: tensor.clone() for name, tensor in trainer.net.state_dict().items()}
    run(trainer)

    new_terms = [t.name for t in TERMS_SINGLE_PLAYER_V2 if t.name not in {u.name for u in TERMS_SINGLE_PLAYER_V1}]
    assert new_terms and "init_from: weights of" in capsys.readouterr().err
    assert torch.equal(start["policy_head.2.weight"], v1["policy_head.2.weight"])
    assert torch.equal(start["obs_encoder.0.weight"], v1["obs_encoder.0.weight"])
    v2_terms = [t.name for t in TERMS_SINGLE_PLAYER_V2]
    v1_row = [t.name for t in TERMS_SINGLE_PLAYER_V1].index("move_run")
    assert torch.equal(start["value_head.2.weight"][v2_terms.index("move_run")], v1["value_head.2.weight"][v1_row])
    saved = load_file(tmp_path / "v2" / "checkpoint.pt")
    assert saved["config"]["init_from"] == str(tmp_path / "v1")

    resumed = Trainer(config(2, 2, init_from=str(tmp_path / "v1")), tmp_path / "v2", resume=True, tensorboard=False)
    try:  # a resume continues from its own checkpoint, not from the run it started from
        assert torch.equal(resumed.net.state_dict()["policy_head.2.weight"], saved["network"]["policy_head.2.weight"])
    finally:
        resumed.close()


def test_an_observation_grown_at_its_end_gets_zero_weights_and_the_network_acts_as_before(tmp_path):
    # The football envs with episode memory append their values to the v1 features.
    source = _net(("speed",), seed=0)
    _saved(tmp_path, source)
    torch.manual_seed(2)
    target = StyleActorCritic(obs_dim=8, style_dim=3, n_actions=4, n_ids=1, state_dim=None, config=SMALL,
                              value_terms=("speed",))
    warm_start(target, tmp_path, "highway")

    obs, style = torch.randn(6, 5), torch.rand(6, 3)
    mask, ids = torch.ones(6, 4, dtype=torch.bool), torch.zeros(6, dtype=torch.long)
    memory = torch.randn(6, 3)
    with torch.no_grad():
        want = source(obs, style, mask, ids)
        got = target(torch.cat([obs, memory], -1), style, mask, ids)
    assert torch.allclose(got[0], want[0]) and torch.allclose(got[1], want[1])
    first = target.state_dict()["obs_encoder.0.weight"]
    assert torch.count_nonzero(first[:, 5:8]) == 0
    assert torch.equal(first[:, 8:], source.state_dict()["obs_encoder.0.weight"][:, 5:])  # the agent-id column

    smaller = StyleActorCritic(obs_dim=4, style_dim=3, n_actions=4, n_ids=1, state_dim=None, config=SMALL,
                               value_terms=("speed",))
    with pytest.raises(CheckpointError, match="obs_dim 5 \\(this run: 4\\)"):
        warm_start(smaller, tmp_path, "highway")
