"""Every scenario as fixed-size arrays: the learner's view of an env.

An adapter has ``n_slots`` agent slots (1 for highway, the team for the small
football scenarios, both teams in 5v5). Each step it returns, per slot, the
policy input (features, style, action mask, agent identity, centralized state)
and reward, plus whether the slot is live. A 5v5 episode can be played
against other agents (``mode="agents"``: all 8 slots live) or the built-in AI
(``mode="builtin:<difficulty>"``: team 1's slots idle).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from envs.styles import get_spec

HIGHWAY_ACTIONS = 5


@dataclass
class SlotArrays:
    """One observation of every slot of one env."""

    obs: np.ndarray  # (n, obs_dim) float32
    style: np.ndarray  # (n, style_dim)
    mask: np.ndarray  # (n, n_actions) bool
    state: np.ndarray | None  # (n, state_dim) or None
    live: np.ndarray  # (n,) bool


@dataclass
class EpisodeSummary:
    """What the learner logs of a finished episode."""

    mode: str
    steps: int
    style: dict[str, np.ndarray]  # team -> style vector at the end
    term_returns: dict[str, dict[str, float]]  # team -> term -> summed weighted reward (mean over players)
    metrics: dict[str, dict[str, float]]  # team -> episode metrics
    result: dict[str, int] = field(default_factory=dict)  # team -> +1 / 0 / -1 (football)
    records: dict[str, dict] = field(default_factory=dict)  # team -> the env's episode record (what criteria judge)


@dataclass
class StepResult:
    arrays: SlotArrays
    rewards: np.ndarray  # (n,)
    term_rewards: np.ndarray  # (n, len(term_names)): the reward terms of each slot; their sum is ``rewards``
    done: bool
    truncated: bool  # the episode was cut, not ended: bootstrap from ``final``
    final: SlotArrays | None  # the last observation of a cut episode
    summary: EpisodeSummary | None


class HighwayAdapter:
    """``lcmsp/HighwayStyle-v<version>``: one slot; the style is the observation's tail."""

    n_slots = 1
    n_ids = 1
    n_actions = HIGHWAY_ACTIONS
    state_dim = None
    teams = ("ego",)

    def __init__(self, env_version: int = 0, **env_kwargs) -> None:
        from envs.versions import make_highway_env

        self.env = make_highway_env(env_version, **env_kwargs)
        self.term_names = tuple(self.env.reward_term_names)
        self.spec = get_spec("highway")
        self.style_dim = self.spec.dim
        self.obs_dim = int(self.env.observation_space.shape[0]) - self.style_dim
        self.slot_ids = np.zeros(1, dtype=np.int64)
        self.slot_team = np.zeros(1, dtype=np.int64)
        self._terms: dict[str, float] = {}

    def _arrays(self, observation: np.ndarray) -> SlotArrays:
        observation = np.asarray(observation, dtype=np.float32)
        return SlotArrays(obs=observation[None, :self.obs_dim], style=observation[None, self.obs_dim:],
                          mask=np.ones((1, HIGHWAY_ACTIONS), dtype=bool), state=None, live=np.ones(1, dtype=bool))

    def reset(self, seed: int, mode: str = "agents", styles: dict[str, np.ndarray] | None = None) -> SlotArrays:
        """``styles``: ``{"ego": vector}`` to fix the episode's style; None lets the env draw one."""
        options = {"style": styles["ego"]} if styles else None
        observation, _ = self.env.reset(seed=seed, options=options)
        self._terms = {}
        self._steps = 0
        return self._arrays(observation)

    def step(self, actions: np.ndarray) -> StepResult:
        observation, reward, terminated, truncated, info = self.env.step(int(actions[0]))
        self._steps += 1
        for name, value in info["reward_terms"].items():
            self._terms[name] = self._terms.get(name, 0.0) + float(value)
        arrays = self._arrays(observation)
        done = bool(terminated or truncated)
        summary = None
        if done:
            summary = EpisodeSummary(mode="agents", steps=self._steps, style={"ego": self.env.style},
                                     term_returns={"ego": dict(self._terms)}, metrics={"ego": info["episode_metrics"]},
                                     records={"ego": info["episode_metrics"]})
        terms = np.array([[info["reward_terms"][name] for name in self.term_names]], dtype=np.float32)
        return StepResult(arrays, np.array([reward], dtype=np.float32), terms, done, bool(truncated and not terminated),
                          arrays if truncated and not terminated else None, summary)

    def set_style(self, slot_team: str, style) -> None:
        self.env.set_style(style)

    def close(self) -> None:
        self.env.close()


class FootballAdapter:
    """A football PettingZoo env as slots; in 5v5 slots 0-3 are team_0 and 4-7 team_1."""

    n_actions = 19

    def __init__(self, scenario: str, env_version: int = 0, **env_kwargs) -> None:
        import importlib

        from envs.versions import football_module_name

        self._module = importlib.import_module(football_module_name(scenario, env_version))
        self.term_names = tuple(term.name for term in self._module.SCENARIO.reward_terms)
        self._env_kwargs = env_kwargs
        self.scenario = scenario
        self.spec = get_spec(scenario)
        self._envs: dict[str, object] = {}
        self.env = self._env_for("agents" if self._module.SCENARIO.both_teams_can_be_agents else "builtin")
        self.slots = list(self.env.possible_agents)
        self.n_slots = len(self.slots)
        self.teams = self.env.teams
        self.n_ids = self._module.SCENARIO.outfield_per_team
        self.slot_ids = np.array([int(agent.rsplit("_", 1)[1]) for agent in self.slots], dtype=np.int64)
        self.slot_team = np.array([self.teams.index(agent.rsplit("_player_", 1)[0]) for agent in self.slots])
        self.obs_dim = self.env.layout.dim
        self.style_dim = self.spec.dim
        self.state_dim = self.env.layout.state_dim
        self._obs: dict = {}

    def _env_for(self, kind: str):
        if kind not in self._envs:
            options = dict(self._env_kwargs)
            if kind == "builtin" and self._module.SCENARIO.both_teams_can_be_agents:
                options["opponent"] = "builtin_ai"
            self._envs[kind] = self._module.parallel_env(**options)
        return self._envs[kind]

    def _arrays(self, observations: dict) -> SlotArrays:
        n = self.n_slots
        obs = np.zeros((n, self.obs_dim), dtype=np.float32)
        style = np.zeros((n, self.style_dim), dtype=np.float32)
        mask = np.zeros((n, self.n_actions), dtype=bool)
        mask[:, 0] = True  # idle slots still need one legal action for the batch
        live = np.zeros(n, dtype=bool)
        state = np.zeros((n, self.state_dim), dtype=np.float32)
        team_states = {team: self.env.team_state(team) for team in self.env.teams}
        for index, agent in enumerate(self.slots):
            if agent in observations:
                o = observations[agent]
                obs[index], style[index], mask[index] = o["observation"], o["style"], o["action_mask"]
                state[index] = team_states[agent.rsplit("_player_", 1)[0]]
                live[index] = True
        return SlotArrays(obs, style, mask, state, live)

    def reset(self, seed: int, mode: str = "agents", styles: dict[str, np.ndarray] | None = None) -> SlotArrays:
        """``mode``: ``"agents"`` or ``"builtin:<difficulty>"`` (5v5: team_1 on the built-in AI).

        ``styles``: team -> style vector for the episode (teams the env does not
        have are ignored); None lets the env draw them.
        """
        options = {}
        if mode.startswith("builtin"):
            self.env = self._env_for("builtin")
            if ":" in mode:
                options["opponent_difficulty"] = float(mode.split(":", 1)[1])
        else:
            self.env = self._env_for("agents")
        self._mode = mode
        if styles:
            options["styles"] = {team: style for team, style in styles.items() if team in self.env.teams}
        self._obs, _ = self.env.reset(seed=seed, options=options)
        self._terms = {team: {} for team in self.env.teams}
        self._steps = 0
        return self._arrays(self._obs)

    def step(self, actions: np.ndarray) -> StepResult:
        live = {agent: int(actions[i]) for i, agent in enumerate(self.slots) if agent in self._obs}
        self._obs, rewards, terminations, truncations, infos = self.env.step(live)
        self._steps += 1
        reward_array = np.array([rewards.get(agent, 0.0) for agent in self.slots], dtype=np.float32)
        term_array = np.zeros((self.n_slots, len(self.term_names)), dtype=np.float32)
        for index, agent in enumerate(self.slots):
            if agent in infos:
                terms = infos[agent]["reward_terms"]
                term_array[index] = [terms[name] for name in self.term_names]
        players = self._module.SCENARIO.outfield_per_team
        for agent, info in infos.items():
            sums = self._terms[info["team"]]
            for name, value in info["reward_terms"].items():
                sums[name] = sums.get(name, 0.0) + value / players
        done = not self.env.agents
        summary = None
        if done:
            metrics = next(iter(infos.values()))["episode_metrics"]
            summary = EpisodeSummary(
                mode=self._mode, steps=self._steps,
                style={team: self.env.style(f"{team}_player_0") for team in self.env.teams},
                term_returns=self._terms, metrics=metrics,
                result={team: int(np.sign(m["score"] - m["goals_conceded"])) for team, m in metrics.items()},
                records={team: self.env.team_stats(team).to_json() for team in metrics},
            )
            self._obs = {}
        truncated = done and any(truncations.values()) and not any(terminations.values())
        return StepResult(self._arrays(self._obs) if not done else self._empty(), reward_array, term_array, done,
                          truncated, None, summary)

    def _empty(self) -> SlotArrays:
        return self._arrays({})

    def close(self) -> None:
        for env in self._envs.values():
            env.close()


def make_adapter(scenario: str, env_version: int = 0, **env_kwargs):
    """The adapter of a scenario by its CLI name, on version ``env_version`` of its env."""
    from envs.versions import check_version

    check_version(scenario, env_version)
    if scenario == "highway":
        return HighwayAdapter(env_version, **env_kwargs)
    return FootballAdapter(scenario, env_version, **env_kwargs)
