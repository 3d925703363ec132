"""MATD3 networks: actors pi_i(o_i) and per-agent twin critics Q_i(o, a) (CTDE) or Q_i(o_i, a_i) (DTDE)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import FlattenExtractor, create_mlp
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_quadmarl.common.equivariance import GroupAveragedNet, Mirror
from sb3_quadmarl.common.optim import CachedTrainingMode, frozen, optimizer_defaults
from sb3_quadmarl.common.precision import check_q_offset, fp32_output, with_fp32_output
from sb3_quadmarl.common.zoom import Zoom, ZoomExtractor

Slices = list[tuple[int, int]]
MODES = ("ctde", "dtde")


class MultiAgentActor(BasePolicy):
    """One MLP per agent on its observation slice; outputs concatenated in joint-action order.

    :param observation_space: the joint observation space. :param action_space: the joint action space.
    :param obs_slices: (start, stop) of each agent's observation in the joint observation.
    :param action_slices: (start, stop) of each agent's action; together they tile the joint action.
    :param net_archs: hidden widths of each agent's MLP (tanh output).
    :param activation_fn: activation of the hidden layers.
    :param agent_mirrors: per agent, the mirrors its actor is averaged over
        (:class:`~sb3_quadmarl.common.equivariance.GroupAveragedNet`); empty or ``None``: the MLP.
    """

    def __init__(self, observation_space: spaces.Box, action_space: spaces.Box, obs_slices: Slices, action_slices: Slices,
                 net_archs: list[list[int]], activation_fn: type[nn.Module] = nn.ReLU, agent_mirrors: list[list[Mirror]] | None = None) -> None:
        super().__init__(observation_space, action_space, features_extractor=FlattenExtractor(observation_space), squash_output=True)
        order = sorted(range(len(action_slices)), key=lambda i: action_slices[i][0])
        stops = [0] + [action_slices[i][1] for i in order]
        if [action_slices[i][0] for i in order] != stops[:-1] or stops[-1] != get_action_dim(action_space):
            raise ValueError(f"agent action slices {action_slices} must tile the joint action of size {get_action_dim(action_space)}")
        self.obs_slices, self.action_slices, self.net_archs, self.activation_fn = obs_slices, action_slices, net_archs, activation_fn
        self._order = order
        self.agent_mirrors = agent_mirrors or [[] for _ in obs_slices]
        if len(self.agent_mirrors) != len(obs_slices):
            raise ValueError(f"agent_mirrors needs one list per agent ({len(obs_slices)}), got {len(self.agent_mirrors)}")
        mlps = [nn.Sequential(*create_mlp(o[1] - o[0], a[1] - a[0], arch, activation_fn, squash_output=True))
                for o, a, arch in zip(obs_slices, action_slices, net_archs)]
        self.agents = nn.ModuleList(GroupAveragedNet(mlp, mirrors) if mirrors else mlp for mlp, mirrors in zip(mlps, self.agent_mirrors))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("normalize_images", None)
        return data | dict(obs_slices=self.obs_slices, action_slices=self.action_slices, net_archs=self.net_archs,
                           activation_fn=self.activation_fn, agent_mirrors=self.agent_mirrors)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        features = self.extract_features(obs, self.features_extractor)
        return th.cat([self.agents[i](features[:, slice(*map(int, self.obs_slices[i]))]) for i in self._order], dim=1)

    def _predict(self, observation: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return self(observation)

    def agent_grads(self) -> list[list[th.Tensor]]:
        """Each agent's parameter gradients (for per-agent gradient clipping)."""
        return [[p.grad for p in net.parameters() if p.grad is not None] for net in self.agents]

    def agent_network(self, i: int) -> nn.Module:
        """Agent i's own actor, o_i -> a_i in [-1, 1] (its MLP or the MLP's group average)."""
        return self.agents[i]


class MultiAgentCritic(BaseModel):
    """``n_critics`` Q-heads per agent. CTDE heads read the joint (obs, action); DTDE heads only
    their agent's slices.

    :param observation_space: the joint observation space. :param action_space: the joint action space.
    :param obs_slices: (start, stop) of each agent's observation. :param action_slices: (start, stop) of its action.
    :param net_arch: hidden widths of every Q-head. :param mode: ``"ctde"`` or ``"dtde"``.
    :param n_critics: Q-heads per agent. :param activation_fn: activation of the hidden layers.
    :param batched: run every head in one batched matmul per layer (inputs gathered per head,
        zero-padded for DTDE); ``False``: one MLP per head, SB3's ``ContinuousCritic`` layout.
    :param zoom: (observation column, factor) pairs the heads also read as clip(k o_c, -1, 1)
        (a DTDE head those of its agent's columns).
    :param q_offset: a constant added to every head's output outside the weights, or one per agent.
    """

    def __init__(self, observation_space: spaces.Box, action_space: spaces.Box, obs_slices: Slices, action_slices: Slices,
                 net_arch: list[int], mode: str = "ctde", n_critics: int = 2, activation_fn: type[nn.Module] = nn.ReLU,
                 batched: bool = True, zoom: Zoom | None = None, q_offset: float | Sequence[float] = 0.0) -> None:
        super().__init__(observation_space, action_space, features_extractor=ZoomExtractor(observation_space, zoom))
        self.q_offset = check_q_offset(q_offset, len(obs_slices))
        agent_offsets = list(self.q_offset) if isinstance(self.q_offset, list) else [self.q_offset] * len(obs_slices)
        self.zoom = self.features_extractor.zoom
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.obs_slices, self.action_slices, self.net_arch = obs_slices, action_slices, net_arch
        self.mode, self.n_critics, self.activation_fn, self.batched = mode, n_critics, activation_fn, batched
        self.activation = activation_fn()
        self.n_agents = len(obs_slices)
        n_obs, obs_dim = observation_space.shape[0], self.features_extractor.features_dim
        joint = list(range(obs_dim + get_action_dim(action_space)))
        inputs = []  # input columns of each agent's heads, in the joint (obs, zoomed obs, action) vector
        for o, a in zip(obs_slices, action_slices):
            zoomed = [n_obs + j for j, (c, _) in enumerate(self.zoom) if o[0] <= c < o[1]]
            inputs.append(joint if mode == "ctde" else list(range(o[0], o[1])) + zoomed + [obs_dim + j for j in range(a[0], a[1])])
        # SB3 ContinuousCritic's construction order, so the initial weights match stock TD3 for the same seed
        heads = [nn.Sequential(*create_mlp(len(inputs[i]), 1, net_arch, activation_fn)) for i in range(self.n_agents) for _ in range(n_critics)]
        head_inputs = [inputs[h // n_critics] for h in range(len(heads))]
        if not batched:
            self.heads = nn.ModuleList(with_fp32_output(head, agent_offsets[h // n_critics]) for h, head in enumerate(heads))
            self._inputs = [th.tensor(cols) for cols in head_inputs]
            return
        self.register_buffer("head_offsets", th.tensor([agent_offsets[h // n_critics] for h in range(len(heads))]).view(-1, 1, 1), persistent=False)
        width = max(len(cols) for cols in head_inputs)
        pad = len(joint)  # index of a constant-zero column appended to the input
        self.register_buffer("input_index", th.tensor([cols + [pad] * (width - len(cols)) for cols in head_inputs]), persistent=False)
        self.weights, self.biases = nn.ParameterList(), nn.ParameterList()
        linears = [[m for m in head if isinstance(m, nn.Linear)] for head in heads]
        for layer in range(len(linears[0])):
            w = th.zeros(len(heads), width if layer == 0 else linears[0][layer].in_features, linears[0][layer].out_features)
            for h, head in enumerate(linears):
                w[h, : head[layer].in_features] = head[layer].weight.detach().T
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(th.stack([head[layer].bias.detach() for head in linears])[:, None, :]))

    def agent_grads(self) -> list[list[th.Tensor]]:
        """Each agent's share of the parameter gradients, as views (for per-agent clipping)."""
        k = self.n_critics
        if not self.batched:
            return [[p.grad for head in self.heads[i * k : (i + 1) * k] for p in head.parameters() if p.grad is not None] for i in range(self.n_agents)]
        params = [p for p in (*self.weights, *self.biases) if p.grad is not None]
        return [[p.grad[i * k : (i + 1) * k] for p in params] for i in range(self.n_agents)]

    def _batched(self, x: th.Tensor, heads: slice | None = None) -> th.Tensor:
        """x: (H', B, D) joint inputs of the heads ``heads`` (the first H' when None) -> (H', B, 1)."""
        x = th.cat([x, x.new_zeros(x.shape[:-1] + (1,))], dim=-1)
        heads = slice(0, x.shape[0]) if heads is None else heads  # a slice is a view of the weights, never a copy
        h = th.gather(x, 2, self.input_index[heads][:, None, :].expand(-1, x.shape[1], -1))
        last = len(self.weights) - 1
        for layer, (w, b) in enumerate(zip(self.weights, self.biases)):
            w, b = w[heads], b[heads]
            if layer < last:
                h = self.activation(th.baddbmm(b, h, w))
            else:  # one output per head: a product and a sum, which this CPU runs ~5x faster than a batched matrix-vector product
                with fp32_output(h):  # Q ~ 100 must resolve 0.01: never a bf16 output
                    h = (h.float() * w.transpose(1, 2)).sum(dim=-1, keepdim=True) + b
        return h + self.head_offsets[heads]  # each head's agent's q_offset (the same fp32 sum as adding one number)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Every head on the same joint (obs, actions): (n_agents, n_critics, B, 1)."""
        x = th.cat([self.extract_features(obs, self.features_extractor), actions], dim=-1)
        if self.batched:
            q = self._batched(x.expand(self.n_agents * self.n_critics, -1, -1))
        else:
            q = th.stack([head(x[:, cols]) for head, cols in zip(self.heads, self._inputs)])
        return q.view(self.n_agents, self.n_critics, *q.shape[1:])

    def agent_q1(self, obs: th.Tensor, agent_actions: th.Tensor) -> th.Tensor:
        """Q_{i,1}(s, a^(i)) for each agent i with its own joint action a^(i) (n_agents, B, A):
        (n_agents, B, 1). The critic's own parameters get no gradient from this call."""
        features = self.extract_features(obs, self.features_extractor)
        x = th.cat([features.expand(self.n_agents, -1, -1), agent_actions], dim=-1)
        heads = slice(0, self.n_agents * self.n_critics, self.n_critics)  # each agent's first head
        with frozen(self):
            if self.batched:
                return self._batched(x, heads)
            return th.stack([self.heads[h](x[j][:, self._inputs[h]]) for j, h in enumerate(range(*heads.indices(len(self.heads))))])


class MATD3Policy(CachedTrainingMode, TD3Policy):
    """TD3 policy with :class:`MultiAgentActor` and :class:`MultiAgentCritic`.

    :param obs_slices: per-agent observation (start, stop); ``None``: one agent sees everything.
    :param action_slices: per-agent action (start, stop); ``None``: one agent owns everything.
    :param mode: ``"ctde"`` (centralized critics) or ``"dtde"`` (independent critics).
    :param actor_net_archs: hidden widths per agent (paper: [[16, 16], [8, 8]]).
    :param critic_net_arch: hidden widths of every Q-head (paper: [512, 512]).
    :param batched_critics: evaluate all heads as one batched network.
    :param optimizer_class: AdamW, as in the paper (fused where torch has it and no
        ``optimizer_kwargs`` are given); one optimizer per role over all agents.
    :param critic_zoom: (observation column, factor) pairs the critics also read at a finer
        scale (the algorithm's ``critic_zoom`` fills it).
    :param q_offset: a constant added to every Q-head's output outside the weights (not trained,
        not weight-decayed; 0 as in the paper), or one per agent.
    :param actor_mirrors: per agent, the mirrors its actor is averaged over (the algorithm's
        ``equivariant_actor`` fills it); ``None``: the paper's actors.
    Other arguments (``activation_fn``, ``optimizer_kwargs``, ``n_critics``) as ``TD3Policy``'s.
    """

    def __init__(self, observation_space: spaces.Box, action_space: spaces.Box, lr_schedule: Schedule, obs_slices: Slices | None = None,
                 action_slices: Slices | None = None, mode: str = "ctde", actor_net_archs: list[list[int]] | None = None,
                 critic_net_arch: list[int] | None = None, batched_critics: bool = True, activation_fn: type[nn.Module] = nn.ReLU,
                 optimizer_class: type[th.optim.Optimizer] = th.optim.AdamW, optimizer_kwargs: dict[str, Any] | None = None,
                 n_critics: int = 2, critic_zoom: Zoom | None = None, q_offset: float | list[float] = 0.0,
                 actor_mirrors: list[list[Mirror]] | None = None) -> None:
        self.actor_mirrors = actor_mirrors
        self.critic_zoom = [(int(c), float(k)) for c, k in (critic_zoom or [])]
        self.obs_slices = [tuple(s) for s in obs_slices] if obs_slices else [(0, observation_space.shape[0])]
        self.q_offset = check_q_offset(q_offset, len(self.obs_slices))
        self.action_slices = [tuple(s) for s in action_slices] if action_slices else [(0, get_action_dim(action_space))]
        if len(self.obs_slices) != len(self.action_slices):
            raise ValueError(f"got {len(self.obs_slices)} observation slices but {len(self.action_slices)} action slices")
        default_widths = [[16, 16], [8, 8]] if len(self.obs_slices) == 2 else [[16, 16]] * len(self.obs_slices)
        self.actor_net_archs = actor_net_archs or default_widths
        if len(self.actor_net_archs) != len(self.obs_slices):
            raise ValueError(f"actor_net_archs needs one entry per agent ({len(self.obs_slices)}), got {self.actor_net_archs}")
        self.critic_net_arch = critic_net_arch or [512, 512]
        self.mode, self.batched_critics = mode, batched_critics
        super().__init__(observation_space, action_space, lr_schedule, net_arch={"pi": self.actor_net_archs[0], "qf": self.critic_net_arch},
                         activation_fn=activation_fn, optimizer_class=optimizer_class,
                         optimizer_kwargs=optimizer_defaults(optimizer_class, optimizer_kwargs), n_critics=n_critics)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        for key in ("net_arch", "features_extractor_class", "features_extractor_kwargs", "normalize_images", "share_features_extractor"):
            data.pop(key, None)
        return data | dict(obs_slices=self.obs_slices, action_slices=self.action_slices, mode=self.mode, actor_net_archs=self.actor_net_archs,
                           critic_net_arch=self.critic_net_arch, batched_critics=self.batched_critics, critic_zoom=self.critic_zoom,
                           q_offset=self.q_offset, actor_mirrors=self.actor_mirrors)

    def make_actor(self, features_extractor=None) -> MultiAgentActor:
        return MultiAgentActor(self.observation_space, self.action_space, self.obs_slices, self.action_slices, self.actor_net_archs,
                               self.activation_fn, agent_mirrors=self.actor_mirrors).to(self.device)

    def make_critic(self, features_extractor=None) -> MultiAgentCritic:
        return MultiAgentCritic(self.observation_space, self.action_space, self.obs_slices, self.action_slices, self.critic_net_arch,
                                mode=self.mode, n_critics=self.critic_kwargs["n_critics"], activation_fn=self.activation_fn,
                                batched=self.batched_critics, zoom=self.critic_zoom, q_offset=self.q_offset).to(self.device)


MlpPolicy = MATD3Policy
