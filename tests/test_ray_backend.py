"""The Ray rollout backend on a local Ray instance: same numbers as the local backend, actor failures survived."""

from __future__ import annotations

import warnings

import pytest
import ray  # a required dependency of the ray extra, installed in CI: a missing one fails here, not skips
import torch

from marl.config import NetworkConfig, TrainConfig
from marl.networks import StyleActorCritic
from marl.collector import Collector
from marl.trainer import Trainer

SMALL = {"rollout.batch_size": 128, "rollout.trajectory_length": 32, "network.hidden": 32, "network.style_hidden": 16,
         "rollout.num_workers": 2, "updates": 2, "checkpoint_every": 2}


def _train(tmp_path, backend):
    config = TrainConfig.for_scenario("grf-single-player", **SMALL, **{"rollout.backend": backend})
    trainer = Trainer(config, tmp_path / backend, tensorboard=False)
    try:
        history = trainer.run(progress=False)
    finally:
        trainer.close()
    return trainer, history


@pytest.mark.slow
def test_ray_backend_matches_the_local_backend(ray_session, tmp_path):
    ray_run, ray_history = _train(tmp_path, "ray")
    local_run, local_history = _train(tmp_path, "local")
    assert [vars(h.loss) for h in ray_history] == [vars(h.loss) for h in local_history]
    for name, tensor in local_run.net.state_dict().items():
        assert torch.equal(tensor, ray_run.net.state_dict()[name]), name


@pytest.mark.slow
def test_a_killed_actor_is_restarted_by_ray_and_training_goes_on(ray_session):
    collector = Collector("grf-single-player", num_workers=2, envs_per_worker=1, seed=0, backend="ray",
                          step_timeout_s=5.0)
    try:
        torch.manual_seed(0)
        net = StyleActorCritic(collector.obs_dim, collector.style_dim, collector.n_actions, collector.n_ids,
                               collector.state_dim, NetworkConfig(hidden=16, style_hidden=8))
        collector.start(0, ["self", "self"], ["self", "self"])
        assert collector.collect(net, 8, 0.99, 0.95, 0, {}, lambda: "self").agent_steps == 16
        actor = collector.workers[0].actor
        old_pid = collector.workers[0].pid
        ray.kill(actor, no_restart=False)  # the process dies; Ray's fault tolerance brings it back
        with pytest.warns(RuntimeWarning, match="restarting"):
            broken = collector.collect(net, 8, 0.99, 0.95, 0, {}, lambda: "self")
        assert broken.dropped == 1 and broken.agent_steps == 8
        assert collector.workers[0].actor is actor and collector.workers[0].pid != old_pid
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert collector.collect(net, 8, 0.99, 0.95, 0, {}, lambda: "self").agent_steps == 16
    finally:
        collector.close()


def test_bad_backend_is_refused():
    with pytest.raises(ValueError, match="rollout.backend"):
        TrainConfig.for_scenario("highway", **{"rollout.backend": "slurm"})
    with pytest.raises(ValueError, match="at least 1"):
        TrainConfig.for_scenario("highway", **{"rollout.backend": "ray", "rollout.num_workers": 0})
