"""critic_layer_norm: an agent's Q-heads as Linear -> LayerNorm -> activation at every hidden layer."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_quadmarl import MATD3
from sb3_quadmarl.matd3.policies import MultiAgentCritic

SMALL = dict(learning_starts=50, batch_size=16, seed=0)
OBS, ACT = gym.spaces.Box(-1, 1, (5,), np.float32), gym.spaces.Box(-1, 1, (3,), np.float32)
SLICES = dict(obs_slices=[(0, 3), (3, 5)], action_slices=[(0, 2), (2, 3)])


def critic(layer_norm=None, mode="ctde", **kwargs):
    th.manual_seed(0)
    return MultiAgentCritic(OBS, ACT, **SLICES, net_arch=[32, 32], mode=mode, q_offset=90.0, layer_norm=layer_norm, **kwargs)


def reference_head(c, head, x):
    """Head ``head`` of critic c written out layer by layer with torch's own nn.LayerNorm."""
    h = x[:, c.input_index[head][c.input_index[head] < x.shape[1]]]
    for layer, (w, b) in enumerate(zip(c.weights, c.biases)):
        h = h @ w[head, : h.shape[1]] + b[head, 0]
        if layer < len(c.weights) - 1:
            if c.layer_norm[head // c.n_critics]:
                norm = th.nn.LayerNorm(h.shape[1])
                with th.no_grad():
                    norm.weight.copy_(c.norm_gains[layer][head, 0])
                    norm.bias.copy_(c.norm_biases[layer][head, 0])
                h = norm(h)
            h = th.relu(h)
    return h + c.q_offset


@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_normalized_heads_are_torchs_layer_norm_mlp_and_the_other_agents_heads_the_plain_critics(mode):
    plain, normed = critic(None, mode), critic([False, True], mode)
    for w, v in zip(plain.weights, normed.weights):
        assert th.equal(w, v)  # the same linear weights for the same seed
    with th.no_grad():  # gains and biases away from their initial 1 and 0, so both are checked
        for g, b in zip(normed.norm_gains, normed.norm_biases):
            g.uniform_(0.5, 1.5)
            b.uniform_(-0.2, 0.2)
    s, a = th.rand(64, 5) * 2 - 1, th.rand(64, 3) * 2 - 1
    q, q_plain = normed(s, a), plain(s, a)
    assert th.equal(q[0], q_plain[0])
    x = normed._joint_input(s, a)
    for k in range(2):
        assert th.allclose(q[1, k], reference_head(normed, 2 + k, x), atol=1e-4)
    assert not th.allclose(q[1], q_plain[1], atol=1e-2)


def test_a_hidden_layer_of_a_normalized_head_has_zero_mean_and_unit_variance_across_its_units():
    c = critic([True, True])
    s, a = th.rand(256, 5) * 20 - 10, th.rand(256, 3) * 2 - 1  # inputs far outside [-1, 1]
    x = th.cat([c._joint_input(s, a), th.zeros(256, 1)], dim=-1).expand(4, -1, -1)
    h = th.gather(x, 2, c.input_index[:, None, :].expand(-1, 256, -1))
    pre = c._normalized(th.baddbmm(c.biases[0], h, c.weights[0]), 0, slice(0, 4))
    assert th.allclose(pre.mean(-1), th.zeros(4, 256), atol=1e-5)
    assert th.allclose(pre.var(-1, unbiased=False), th.ones(4, 256), atol=1e-3)


def test_each_agents_gradients_include_its_norm_parameters_and_nothing_of_the_other_agent():
    c = critic([False, True])
    s, a = th.rand(16, 5) * 2 - 1, th.rand(16, 3) * 2 - 1
    c(s, a)[1].sum().backward()
    translation, yaw = c.agent_grads()
    assert all(g.abs().max() == 0 for g in translation)
    assert len(yaw) == len(translation) == 2 * len(c.weights) + 2 * len(c.norm_gains)
    assert all(g.abs().max() > 0 for g in yaw[2 * len(c.weights) :])  # its gains and biases learn
    assert c.norm_gains[0].grad[:2].abs().max() == 0  # the plain agent's unused gains get nothing
    total = sum(p.grad.pow(2).sum() for p in c.parameters() if p.grad is not None)
    assert th.isclose(sum(g.pow(2).sum() for g in translation + yaw), total)


def test_a_plain_critic_has_no_norm_parameters():
    assert len(critic(None).norm_gains) == 0
    assert set(critic(None).state_dict()) == set(critic([False, False]).state_dict())


def test_bad_flags_are_named():
    with pytest.raises(ValueError, match=r"layer_norm needs one flag per agent \(2\), got \[True\]"):
        critic([True])
    with pytest.raises(ValueError, match=r"layer-normalized critics \(critic_layer_norm\) need batched_critics=True"):
        critic([False, True], batched=False)
    env = gym.make("QuadrotorMARL-v0")
    with pytest.raises(ValueError, match=r"critic_layer_norm must be true, false or one of them per agent \(2\), got \[True, False, True\]"):
        MATD3("MlpPolicy", env, policy_kwargs=dict(critic_layer_norm=[True, False, True]), **SMALL)
    with pytest.raises(ValueError, match=r"layer-normalized critics \(critic_layer_norm\) need batched_critics=True"):
        MATD3("MlpPolicy", env, policy_kwargs=dict(critic_layer_norm=True, batched_critics=False), **SMALL)


def test_a_model_with_a_normalized_yaw_critic_trains_saves_and_loads(tmp_path):
    env = gym.make("QuadrotorMARL-v0")
    model = MATD3("MlpPolicy", env, policy_kwargs=dict(critic_net_arch=[32, 32], critic_layer_norm=[False, True]), n_steps=3, **SMALL)
    before = [g.detach().clone() for g in model.critic.norm_gains]
    model.learn(150)
    assert all(not th.equal(g[2:], b[2:]) for g, b in zip(model.critic.norm_gains, before))  # the yaw heads' gains learn
    assert all(not th.equal(t, g) for t, g in zip(model.critic_target.norm_gains, model.critic.norm_gains))  # Polyak, not a copy
    model.save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m")
    assert loaded.policy.critic_layer_norm == [False, True]
    obs, act = th.rand(8, env.observation_space.shape[0]) * 2 - 1, th.rand(8, 5) * 2 - 1
    assert th.equal(loaded.critic(obs, act), model.critic(obs, act))
    assert th.equal(loaded.critic_target(obs, act), model.critic_target(obs, act))
