"""The style-conditioned actor-critic (paper section 4.2, Figure 8).

State features and style parameters go through separate MLP encoders
(Leaky-ReLU); their outputs are concatenated and feed a policy head and a
value head. The style encoder is shared by actor and critic. In multi-agent
scenarios the actor is shared by all agents and also reads a one-hot agent
identity; the critic is centralized: it reads the env's global ``state()``
(from the agent's team's side) with the agent's identity and style. Without a
centralized critic (highway) the value head reads the actor's concatenation.

With a per-term critic (``n_values > 1``) the value head predicts one value
per named reward term, whose sum is the return's value.

With ``value_norm`` (PopArt: van Hasselt et al., NeurIPS 2016) the value head's
last layer predicts each value standardised by a running mean and standard
deviation of its returns, kept as buffers and undone in :meth:`forward`; when
:meth:`update_value_norm` moves them, the last layer is rescaled so that every
prediction stays the same. Terms whose returns differ by orders of magnitude (a
crash's −80 against a lane's 0.2 a step) then weigh alike in the value loss,
and the large ones no longer drive the encoders the actor shares.

Illegal actions get a logit of ``MASKED_LOGIT``, i.e. probability zero.
"""

from __future__ import annotations

import torch
from torch import nn

from marl.config import NetworkConfig

MASKED_LOGIT = -1e9
VALUE_NORM_BETA = 0.99
"""Weight of the past in the value statistics, per update (a memory of about 100 updates)."""
VALUE_NORM_MIN_SCALE = 1e-2
"""Floor of a value's running standard deviation (a term that is always 0 has none)."""


def mlp(sizes: list[int], final_activation: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if final_activation or i < len(sizes) - 2:
            layers.append(nn.LeakyReLU())
    return nn.Sequential(*layers)


class StyleActorCritic(nn.Module):
    """Actor and critic for one scenario; dimensions come from the env adapter."""

    def __init__(self, obs_dim: int, style_dim: int, n_actions: int, n_ids: int, state_dim: int | None,
                 config: NetworkConfig, value_terms: tuple[str, ...] | None = None) -> None:
        """``value_terms``: the reward terms of a per-term critic, one value each; None for one scalar value."""
        super().__init__()
        self.config = config
        self.obs_dim, self.style_dim, self.n_actions, self.n_ids = obs_dim, style_dim, n_actions, n_ids
        self.value_terms = None if value_terms is None else tuple(value_terms)
        n_values = 1 if value_terms is None else len(self.value_terms)
        if n_values < 1:
            raise ValueError("a per-term critic needs at least one reward term")
        self.n_values = n_values
        self.centralized = state_dim is not None
        h, hs = config.hidden, config.style_hidden
        self.obs_encoder = mlp([obs_dim + n_ids] + [h] * config.layers)
        self.style_encoder = mlp([style_dim] + [hs] * config.layers)
        self.policy_head = mlp([h + hs, h, n_actions], final_activation=False)
        if self.centralized:
            self.state_encoder = mlp([state_dim + n_ids] + [h] * config.layers)
        self.value_head = mlp([h + hs, h, n_values], final_activation=False)
        self.value_norm = config.value_norm
        if self.value_norm:
            self.register_buffer("value_loc", torch.zeros(n_values))
            self.register_buffer("value_scale", torch.ones(n_values))
            # Exponential moving averages of the returns' first and second moments, and their total weight.
            self.register_buffer("value_moments", torch.zeros(3, n_values))

    def _ids(self, agent_ids: torch.Tensor) -> torch.Tensor:
        return nn.functional.one_hot(agent_ids.long(), self.n_ids).float()

    def forward(self, obs: torch.Tensor, style: torch.Tensor, mask: torch.Tensor, agent_ids: torch.Tensor,
                state: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Masked logits (B, n_actions) and values (B, n_values)."""
        ids = self._ids(agent_ids)
        style_features = self.style_encoder(style)
        actor_features = torch.cat([self.obs_encoder(torch.cat([obs, ids], -1)), style_features], -1)
        logits = self.policy_head(actor_features).masked_fill(~mask.bool(), MASKED_LOGIT)
        if self.centralized:
            critic_features = torch.cat([self.state_encoder(torch.cat([state, ids], -1)), style_features], -1)
        else:
            critic_features = actor_features
        values = self.value_head(critic_features)
        if self.value_norm:
            values = values * self.value_scale + self.value_loc
        return logits, values

    @torch.no_grad()
    def update_value_norm(self, returns: torch.Tensor, beta: float = VALUE_NORM_BETA) -> None:
        """Move the value statistics toward a batch of returns (B, n_values), keeping every prediction the same."""
        if not self.value_norm:
            raise RuntimeError("this network has no value normalisation (NetworkConfig.value_norm is False)")
        returns = returns.reshape(returns.shape[0], -1).to(self.value_loc.dtype)
        moments = self.value_moments
        moments[0] = beta * moments[0] + (1 - beta)
        moments[1] = beta * moments[1] + (1 - beta) * returns.mean(0)
        moments[2] = beta * moments[2] + (1 - beta) * (returns ** 2).mean(0)
        loc = moments[1] / moments[0]  # debiased: the first batch sets them exactly
        scale = (moments[2] / moments[0] - loc ** 2).clamp_min(0.0).sqrt().clamp_min(VALUE_NORM_MIN_SCALE)
        last = self.value_head[-1]
        last.weight.mul_((self.value_scale / scale)[:, None])
        last.bias.copy_((self.value_scale * last.bias + self.value_loc - loc) / scale)
        self.value_loc.copy_(loc)
        self.value_scale.copy_(scale)

    @torch.no_grad()
    def act(self, obs, style, mask, agent_ids, state=None, generator: torch.Generator | None = None,
            deterministic: bool = False, temperature: float = 1.0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sampled (or greedy) actions, their log-probabilities and the values (B, n_values), for one batch of agents.

        ``temperature`` divides the logits before sampling (below 1 the likely actions are drawn more often); the
        log-probabilities are the policy's own."""
        logits, values = self.forward(obs, style, mask, agent_ids, state)
        if deterministic:
            actions = logits.argmax(-1)
        else:
            probs = torch.softmax(logits if temperature == 1.0 else logits / temperature, -1)
            actions = torch.multinomial(probs, 1, generator=generator).squeeze(-1)
        log_probs = torch.log_softmax(logits, -1).gather(-1, actions[:, None]).squeeze(-1)
        return actions, log_probs, values
