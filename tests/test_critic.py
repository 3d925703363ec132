"""MultiAgentCritic: each agent's first head for the actors, each agent's share of the gradient."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_quadmarl.matd3.policies import MultiAgentCritic

OBS, ACT = gym.spaces.Box(-1, 1, (5,), np.float32), gym.spaces.Box(-1, 1, (3,), np.float32)
SLICES = dict(obs_slices=[(0, 3), (3, 5)], action_slices=[(0, 2), (2, 3)])


def critic(mode="ctde", batched=True):
    th.manual_seed(0)
    return MultiAgentCritic(OBS, ACT, **SLICES, net_arch=[32, 32], mode=mode, q_offset=[90.0, 30.0], batched=batched)


@pytest.mark.parametrize("batched", [True, False])
@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_agent_q1_is_each_agents_first_head_on_its_own_joint_action(mode, batched):
    c = critic(mode, batched)
    s, a = th.rand(16, 5) * 2 - 1, th.rand(2, 16, 3) * 2 - 1
    q1 = c.agent_q1(s, a)
    assert q1.shape == (2, 16, 1)
    for i in range(2):
        assert th.allclose(q1[i], c(s, a[i])[i, 0], atol=1e-5)
    assert not th.allclose(q1[0], c(s, a[1])[0, 0], atol=1e-3)  # agent 0's action set is its own


@pytest.mark.parametrize("batched", [True, False])
def test_the_yaw_agents_heads_send_gradient_to_its_own_share_only(batched):
    c = critic(batched=batched)
    s, a = th.rand(16, 5) * 2 - 1, th.rand(16, 3) * 2 - 1
    c(s, a)[1].sum().backward()
    translation, yaw = c.agent_grads()
    assert all(g.abs().max() == 0 for g in translation)
    assert any(g.abs().max() > 0 for g in yaw)
    total = sum(p.grad.pow(2).sum() for p in c.parameters() if p.grad is not None)
    assert th.isclose(sum(g.pow(2).sum() for g in translation + yaw), total)  # the shares partition the gradient
