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

from envs.scenarios import Scenario, get_scenario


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
    curriculum_start: bool = False  # the episode started from a curriculum start, not the scenario's own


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
    """Highway's one-agent ``ParallelEnv`` (``envs.highway.parallel``) as one slot."""

    n_slots = 1
    n_ids = 1
    state_dim = None
    teams = ("ego",)

    def __init__(self, scenario: Scenario | str, env_version: int = 0, **env_kwargs) -> None:
        self.scenario = get_scenario(scenario)
        self.env = self.scenario.make_env(env_version, **env_kwargs)
        self.n_actions = self.scenario.n_actions
        self.term_names = tuple(self.env.reward_term_names)
        self.spec = self.scenario.spec
        self.style_dim = self.spec.dim
        self.obs_dim = int(self.env.observation_space("ego")["observation"].shape[0])
        self.slot_ids = np.zeros(1, dtype=np.int64)
        self.slot_team = np.zeros(1, dtype=np.int64)
        self._terms: dict[str, float] = {}

    def _arrays(self, observation: dict) -> SlotArrays:
        return SlotArrays(obs=observation["observation"][None], style=observation["style"][None],
                          mask=observation["action_mask"][None].astype(bool), state=None, live=np.ones(1, dtype=bool))

    def reset(self, seed: int, mode: str = "agents", styles: dict[str, np.ndarray] | None = None) -> SlotArrays:
        """``styles``: ``{"ego": vector}`` to fix the episode's style; None lets the env draw one."""
        options = {"styles": {"ego": styles["ego"]}} if styles else None
        observations, _ = self.env.reset(seed=seed, options=options)
        self._terms = {}
        self._steps = 0
        return self._arrays(observations["ego"])

    def step(self, actions: np.ndarray) -> StepResult:
        observations, rewards, terminations, truncations, infos = self.env.step({"ego": int(actions[0])})
        info, terminated, truncated = infos["ego"], terminations["ego"], truncations["ego"]
        self._steps += 1
        for name, value in info["reward_terms"].items():
            self._terms[name] = self._terms.get(name, 0.0) + float(value)
        arrays = self._arrays(observations["ego"])
        done = bool(terminated or truncated)
        summary = None
        if done:
            summary = EpisodeSummary(mode="agents", steps=self._steps, style={"ego": self.env.style("ego")},
                                     term_returns={"ego": dict(self._terms)}, metrics={"ego": info["episode_metrics"]},
                                     records={"ego": info["episode_metrics"]})
        terms = np.array([[info["reward_terms"][name] for name in self.term_names]], dtype=np.float32)
        return StepResult(arrays, np.array([rewards["ego"]], dtype=np.float32), terms, done,
                          bool(truncated and not terminated), arrays if truncated and not terminated else None, summary)

    def set_style(self, slot_team: str, style) -> None:
        self.env.set_style("ego", style)

    def close(self) -> None:
        self.env.close()


class FootballAdapter:
    """A football PettingZoo env as slots; in 5v5 slots 0-3 are team_0 and 4-7 team_1."""

    def __init__(self, scenario: Scenario | str, env_version: int = 0, **env_kwargs) -> None:
        self.scenario = get_scenario(scenario)
        self._version = env_version
        self._env_kwargs = env_kwargs
        self.spec = self.scenario.spec
        self.n_actions = self.scenario.n_actions
        self.env = self.scenario.make_env(env_version, **env_kwargs)
        self._grf = self.env.scenario  # the env's FootballScenario: players per team, who the opponent can be
        # Small scenarios always play the built-in AI: one env serves both modes.
        self._envs: dict[str, object] = ({"agents": self.env} if self._grf.both_teams_can_be_agents
                                         else {"agents": self.env, "builtin": self.env})
        self.term_names = tuple(self.env.rewards.names)
        self.slots = list(self.env.possible_agents)
        self.n_slots = len(self.slots)
        self.teams = self.env.teams
        self.n_ids = self._grf.outfield_per_team
        self.slot_ids = np.array([int(agent.rsplit("_", 1)[1]) for agent in self.slots], dtype=np.int64)
        self.slot_team = np.array([self.teams.index(agent.rsplit("_player_", 1)[0]) for agent in self.slots])
        self.obs_dim = self.env.layout.dim
        self.style_dim = self.spec.dim
        self.state_dim = self.env.layout.state_dim
        self._obs: dict = {}

    def _env_for(self, kind: str):
        if kind not in self._envs:
            options = dict(self._env_kwargs)
            if kind == "builtin":
                options["opponent"] = "builtin_ai"
            self._envs[kind] = self.scenario.make_env(self._version, **options)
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
        # Each team's summed terms (mean over its players), in term_names order.
        self._terms = {team: np.zeros(len(self.term_names)) for team in self.env.teams}
        self._steps = 0
        return self._arrays(self._obs)

    def step(self, actions: np.ndarray) -> StepResult:
        live = {agent: int(actions[i]) for i, agent in enumerate(self.slots) if agent in self._obs}
        self._obs, rewards, terminations, truncations, infos = self.env.step(live)
        self._steps += 1
        reward_array = np.array([rewards.get(agent, 0.0) for agent in self.slots], dtype=np.float32)
        term_array = np.zeros((self.n_slots, len(self.term_names)), dtype=np.float32)
        players = self._grf.outfield_per_team
        for index, agent in enumerate(self.slots):
            info = infos.get(agent)
            if info is not None:
                # The env builds reward_terms in its rewards.names order, which term_names is.
                values = np.fromiter(info["reward_terms"].values(), dtype=np.float64, count=len(self.term_names))
                term_array[index] = values
                self._terms[info["team"]] += values / players
        done = not self.env.agents
        summary = None
        if done:
            metrics = next(iter(infos.values()))["episode_metrics"]
            summary = EpisodeSummary(
                mode=self._mode, steps=self._steps,
                style={team: self.env.style(f"{team}_player_0") for team in self.env.teams},
                term_returns={team: dict(zip(self.term_names, sums.tolist())) for team, sums in self._terms.items()},
                metrics=metrics,
                result={team: int(np.sign(m["score"] - m["goals_conceded"])) for team, m in metrics.items()},
                records={team: self.env.team_stats(team).to_json() for team in metrics},
                curriculum_start=self.env.curriculum_start,
            )
            self._obs = {}
        truncated = done and any(truncations.values()) and not any(terminations.values())
        return StepResult(self._arrays(self._obs) if not done else self._empty(), reward_array, term_array, done,
                          truncated, None, summary)

    def _empty(self) -> SlotArrays:
        return self._arrays({})

    def close(self) -> None:
        for env in {id(env): env for env in self._envs.values()}.values():
            env.close()


ADAPTERS = {"teams": FootballAdapter, "one_agent": HighwayAdapter}
"""``Scenario.adapter`` -> the adapter class."""


def make_adapter(scenario: Scenario | str, env_version: int = 0, **env_kwargs):
    """The adapter of a scenario (or its CLI name), on version ``env_version`` of its env."""
    scenario = get_scenario(scenario)
    scenario.check_version(env_version)
    try:
        adapter = ADAPTERS[scenario.adapter]
    except KeyError:
        raise ValueError(f"{scenario.name}: unknown adapter {scenario.adapter!r}; "
                         f"choose one of {', '.join(ADAPTERS)}") from None
    return adapter(scenario, env_version, **env_kwargs)
