"""The football scenarios as BenchMARL tasks (needs ``benchmarl``, which brings TorchRL).

``football_task(name, **env_kwargs)`` is a BenchMARL ``TaskClass`` for any
name of :data:`envs.registry.FOOTBALL_ENVS`; hand it to ``Experiment`` with
any discrete-action algorithm (MAPPO, IPPO, QMIX, ...):

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from envs.benchmarl_tasks import football_task

    Experiment(task=football_task("grf_two_player_v0"), algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

The env is :func:`envs.registry.torchrl_env`: one group ``team_0_player``
(``team_1_player`` too in 5v5 self-play), whose observation is the Table 4
features and the style (``("observation", "observation")``,
``("observation", "style")``), the action mask BenchMARL's policies read, and
the global ``state`` for a centralized critic (MAPPO's). The per-agent infos
(``reward_terms``, ``replaced_action``) are logged as BenchMARL infos.
"""

from __future__ import annotations

from typing import Any, Callable

from benchmarl.environments.common import TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase

from envs import registry


class FootballTask(TaskClass):
    """A BenchMARL task whose ``name`` is a football env name and ``config`` the env's keyword arguments."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device: Any) -> Callable[[], EnvBase]:
        name, config = self.name, dict(self.config)
        return lambda: registry.torchrl_env(name, seed=seed, device=device, **config)

    def supports_continuous_actions(self) -> bool:
        return False

    def supports_discrete_actions(self) -> bool:
        return True

    def max_steps(self, env: EnvBase) -> int:
        return registry.football_module(self.name).SCENARIO.game_duration

    def has_render(self, env: EnvBase) -> bool:
        return False

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._group_entries(env, keep="observation")

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return self._group_entries(env, keep="action_mask")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return self._group_entries(env, keep="info")

    def state_spec(self, env: EnvBase) -> Composite | None:
        return Composite({"state": env.observation_spec["state"].clone()})

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec

    @staticmethod
    def env_name() -> str:
        return "lcmsp_football"

    @staticmethod
    def _group_entries(env: EnvBase, keep: str) -> Composite:
        """The observation spec with only each group's ``keep`` entry (no state)."""
        spec = env.observation_spec.clone()
        for group in env.group_map:
            for key in list(spec[group].keys()):
                if key != keep:
                    del spec[group][key]
        del spec["state"]
        return spec


def football_task(name: str, **env_kwargs: Any) -> FootballTask:
    """The BenchMARL task of football env ``name``; ``env_kwargs`` go to the PettingZoo env."""
    registry.football_module(name)  # a clear error for an unknown name
    return FootballTask(name, env_kwargs)
