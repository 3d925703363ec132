"""Each agent's actor as one module: its observation in, its action in physical units out."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch as th
from torch import nn

from sb3_quadmarl.envs.tasks import AgentSpec, QuadrotorTask


class ExportError(ValueError):
    """A model or an output that cannot be exported, with the reason."""


@dataclass(frozen=True)
class ActionMap:
    """physical = offset + scale * clip(a, -1, 1), per component of one agent's action.

    :param components: (name, unit, meaning) of each component.
    :param scale: per-component scale (physical units per unit of action).
    :param offset: per-component offset (the physical value of a = 0).
    """

    components: tuple[tuple[str, str, str], ...]
    scale: np.ndarray
    offset: np.ndarray

    def to_dict(self) -> dict:
        return {
            "formula": "physical = offset + scale * clip(a, -1, 1), a = the network's tanh output",
            "components": [{"name": n, "unit": u, "meaning": m} for n, u, m in self.components],
            "scale": self.scale.tolist(),
            "offset": self.offset.tolist(),
        }


def action_maps(task: QuadrotorTask) -> dict[str, ActionMap]:
    """Each agent's affine action map, read off the ``task``'s own ``action_to_physical``.

    :raises ExportError: when the task's map is not affine per component.
    """
    n = task.action_dim
    offset = np.asarray(task.action_to_physical(np.zeros(n)), dtype=float)
    scale = np.asarray(task.action_to_physical(np.ones(n)), dtype=float) - offset
    probe = np.linspace(-1.0, 1.0, n)  # a third point: the map must be a line in each component
    if not np.allclose(task.action_to_physical(probe), offset + scale * probe, rtol=1e-12, atol=1e-12):
        raise ExportError(f"the {task.name} task's action_to_physical is not affine per component; cannot fold it into the actor")
    return {
        agent.name: ActionMap(task.action_components[agent.action_slice], scale[agent.action_slice], offset[agent.action_slice])
        for agent in task.agents
    }


class PhysicalActor(nn.Module):
    """An agent's deterministic actor followed by its action map: o_i -> a_i in physical units.

    :param network: the trained MLP, o_i (B, obs_dim) -> a_i (B, action_dim) in [-1, 1].
    :param action_map: the agent's map to physical units.
    """

    def __init__(self, network: nn.Module, action_map: ActionMap) -> None:
        super().__init__()
        self.network = network
        self.register_buffer("scale", th.as_tensor(action_map.scale, dtype=th.float32))
        self.register_buffer("offset", th.as_tensor(action_map.offset, dtype=th.float32))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        # the env clips actions to [-1, 1] before mapping them (tanh already lies within)
        return self.offset + self.scale * self.network(obs).clamp(-1.0, 1.0)


def agent_networks(model, agents: tuple[AgentSpec, ...]) -> dict[str, nn.Module]:
    """Copies of each agent's trained MLP, by agent name.

    :param model: a loaded MATD3, CAPSTD3 or TD3 model. :param agents: the env's agent spec.
    :raises ExportError: when the model's agents are not the env's.
    """
    import copy

    names = getattr(model, "agent_names", None)
    if names is not None:  # MATD3: one network per agent, on its observation slice
        policy = model.policy
        mine = [(a.name, (a.obs_slice.start, a.obs_slice.stop), (a.action_slice.start, a.action_slice.stop)) for a in agents]
        theirs = [(n, tuple(o), tuple(s)) for n, o, s in zip(names, policy.obs_slices, policy.action_slices)]
        if mine != theirs:
            raise ExportError(f"the model's agents (name, observation slice, action slice) {theirs} are not the env's {mine}")
        return {name: copy.deepcopy(model.actor.agent_network(i)).eval() for i, name in enumerate(names)}
    if len(agents) != 1:
        raise ExportError(f"a single-network {type(model).__name__} model cannot be split into the env's {len(agents)} agents {[a.name for a in agents]}")
    actor = model.actor
    if not isinstance(getattr(actor, "mu", None), nn.Sequential):
        raise ExportError(f"{type(model).__name__}'s actor has no deterministic network `mu` (TD3's); only TD3-family models export")
    return {agents[0].name: copy.deepcopy(actor.mu).eval()}


def physical_actors(model, task: QuadrotorTask) -> dict[str, PhysicalActor]:
    """Every agent's :class:`PhysicalActor`, by agent name, in joint-action order.

    :param model: a loaded MATD3, CAPSTD3 or TD3 model. :param task: the env's task.
    """
    maps = action_maps(task)
    nets = agent_networks(model, task.agents)
    return {agent.name: PhysicalActor(nets[agent.name], maps[agent.name]).eval() for agent in task.agents}
