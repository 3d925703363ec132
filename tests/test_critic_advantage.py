"""critic_advantage: an agent's Q-heads as V(s, a_-i) + h(s, a) - h(s, a_-i, 0)."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_quadmarl import MATD3
from sb3_quadmarl.matd3.policies import MultiAgentCritic

SMALL = dict(learning_starts=50, batch_size=16, seed=0)
OBS, ACT = gym.spaces.Box(-1, 1, (5,), np.float32), gym.spaces.Box(-1, 1, (3,), np.float32)
SLICES = dict(obs_slices=[(0, 3), (3, 5)], action_slices=[(0, 2), (2, 3)])


def critic(advantage=None, mode="ctde", **kwargs):
    th.manual_seed(0)
    return MultiAgentCritic(OBS, ACT, **SLICES, net_arch=[32, 32], mode=mode, q_offset=90.0, advantage=advantage, **kwargs)


@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_a_decomposed_head_is_a_value_that_ignores_the_agents_action_plus_the_plain_heads_difference(mode):
    plain, decomposed = critic(None, mode), critic([False, True], mode)
    s = th.rand(64, 5) * 2 - 1
    a = (th.rand(64, 3) * 2 - 1).requires_grad_(True)
    b = a.detach().clone()
    b[:, 2] = th.rand(64) * 2 - 1  # another yaw action, the same translation action
    q, q_plain = decomposed(s, a), plain(s, a)
    assert th.equal(q[0], q_plain[0])  # the plain agent's heads are the plain critic's, weights and all
    assert th.allclose(q[1] - decomposed(s, b)[1], q_plain[1] - plain(s, b)[1], atol=1e-4)
    reference = a.detach().clone()
    reference[:, 2] = 0.0
    value = decomposed._batched(decomposed._joint_input(s, a).expand(2, -1, -1), decomposed.value_of[2:])
    assert th.allclose(decomposed(s, reference)[1], value, atol=1e-4)
    assert th.autograd.grad(value.sum(), a)[0][:, 2].abs().max() == 0  # V never reads the agent's own action
    assert not th.allclose(q[1], q_plain[1], atol=1e-3)  # V is a head of its own, not h(s, a_-i, 0)


def test_agent_q1_is_the_forward_pass_on_each_agents_joint_action():
    c = critic([True, True])
    s, a = th.rand(16, 5) * 2 - 1, th.rand(2, 16, 3) * 2 - 1
    for mean in (False, [False, True], True):
        q1 = c.agent_q1(s, a, mean=mean)
        for i in range(2):
            heads = c(s, a[i])[i]
            expected = heads.mean(0) if (mean if isinstance(mean, bool) else mean[i]) else heads[0]
            assert th.allclose(q1[i], expected, atol=1e-5)


def test_each_agents_gradients_include_its_value_heads_and_nothing_of_the_other_agent():
    c = critic([False, True])
    s, a = th.rand(16, 5) * 2 - 1, th.rand(16, 3) * 2 - 1
    c(s, a)[1].sum().backward()
    translation, yaw = c.agent_grads()
    assert all(g.abs().max() == 0 for g in translation)
    assert len(yaw) == 2 * len(translation)  # its Q-heads' rows and its value heads' rows of every layer
    value_grads = yaw[1::2]
    assert all(g.abs().max() > 0 for g in value_grads)
    total = sum(p.grad.pow(2).sum() for p in c.parameters() if p.grad is not None)
    assert th.isclose(sum(g.pow(2).sum() for g in translation + yaw), total)  # the agents' shares partition the gradient


def test_bad_flags_are_named():
    with pytest.raises(ValueError, match=r"advantage needs one flag per agent \(2\), got \[True\]"):
        critic([True])
    with pytest.raises(ValueError, match=r"advantage-decomposed critics \(critic_advantage\) need batched_critics=True"):
        critic([False, True], batched=False)
    env = gym.make("QuadrotorMARL-v0")
    with pytest.raises(ValueError, match=r"critic_advantage must be true, false or one of them per agent \(2\), got \[True, False, True\]"):
        MATD3("MlpPolicy", env, policy_kwargs=dict(critic_advantage=[True, False, True]), **SMALL)
    with pytest.raises(ValueError, match=r"advantage-decomposed critics \(critic_advantage\) need batched_critics=True"):
        MATD3("MlpPolicy", env, policy_kwargs=dict(critic_advantage=True, batched_critics=False), **SMALL)


def test_a_model_with_a_decomposed_yaw_critic_trains_saves_and_loads(tmp_path):
    env = gym.make("QuadrotorMARL-v0")
    model = MATD3("MlpPolicy", env, policy_kwargs=dict(critic_net_arch=[32, 32], critic_advantage=[False, True]), n_steps=3, **SMALL)
    before = [p.detach().clone() for p in model.critic.parameters()]
    model.learn(150)
    assert all(not th.equal(p, q) for p, q in zip(model.critic.parameters(), before))  # V heads included
    model.save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m")
    assert loaded.policy.critic_advantage == [False, True]
    obs, act = th.rand(8, env.observation_space.shape[0]) * 2 - 1, th.rand(8, 5) * 2 - 1
    assert th.equal(loaded.critic(obs, act), model.critic(obs, act))
    assert th.equal(loaded.critic_target(obs, act), model.critic_target(obs, act))
