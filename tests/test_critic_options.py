"""The per-agent critic options beyond the paper: ``critic_advantage`` (an agent's Q-heads as
V(s, a_-i) + h(s, a) - h(s, a_-i, 0)), ``critic_layer_norm`` (Linear -> LayerNorm -> activation
at every hidden layer of an agent's heads) and the algorithm's ``critic_action_penalty`` (lambda_g
mean_b ||dQ/da_i||^2 added to an agent's critic loss)."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_quadmarl import CAPSTD3, MATD3, validation
from sb3_quadmarl.common.hooked_td3 import action_gradient_penalty
from sb3_quadmarl.matd3.policies import MultiAgentCritic

SMALL = dict(learning_starts=50, batch_size=16, seed=0)
OBS, ACT = gym.spaces.Box(-1, 1, (5,), np.float32), gym.spaces.Box(-1, 1, (3,), np.float32)
SLICES = dict(obs_slices=[(0, 3), (3, 5)], action_slices=[(0, 2), (2, 3)])


def critic(advantage=None, layer_norm=None, mode="ctde", **kwargs):
    th.manual_seed(0)
    return MultiAgentCritic(OBS, ACT, **SLICES, net_arch=[32, 32], mode=mode, q_offset=90.0, advantage=advantage, layer_norm=layer_norm, **kwargs)


# ---- critic_advantage ------------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_a_decomposed_head_is_a_value_that_ignores_the_agents_action_plus_the_plain_heads_difference(mode):
    plain, decomposed = critic(mode=mode), critic(advantage=[False, True], mode=mode)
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
    c = critic(advantage=[True, True])
    s, a = th.rand(16, 5) * 2 - 1, th.rand(2, 16, 3) * 2 - 1
    for mean in (False, [False, True], True):
        q1 = c.agent_q1(s, a, mean=mean)
        for i in range(2):
            heads = c(s, a[i])[i]
            expected = heads.mean(0) if (mean if isinstance(mean, bool) else mean[i]) else heads[0]
            assert th.allclose(q1[i], expected, atol=1e-5)


def yaw_gradient_shares(c):
    """The agents' shares of the gradient of the yaw agent's Q-heads: the translation agent's
    all zero, and together they partition the gradient."""
    s, a = th.rand(16, 5) * 2 - 1, th.rand(16, 3) * 2 - 1
    c(s, a)[1].sum().backward()
    translation, yaw = c.agent_grads()
    assert all(g.abs().max() == 0 for g in translation)
    total = sum(p.grad.pow(2).sum() for p in c.parameters() if p.grad is not None)
    assert th.isclose(sum(g.pow(2).sum() for g in translation + yaw), total)
    return translation, yaw


def test_each_agents_gradients_include_its_value_heads_and_nothing_of_the_other_agent():
    translation, yaw = yaw_gradient_shares(critic(advantage=[False, True]))
    assert len(yaw) == 2 * len(translation)  # its Q-heads' rows and its value heads' rows of every layer
    value_grads = yaw[1::2]
    assert all(g.abs().max() > 0 for g in value_grads)


# ---- critic_layer_norm -----------------------------------------------------------------------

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
    plain, normed = critic(mode=mode), critic(layer_norm=[False, True], mode=mode)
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
    c = critic(layer_norm=[True, True])
    s, a = th.rand(256, 5) * 20 - 10, th.rand(256, 3) * 2 - 1  # inputs far outside [-1, 1]
    x = th.cat([c._joint_input(s, a), th.zeros(256, 1)], dim=-1).expand(4, -1, -1)
    h = th.gather(x, 2, c.input_index[:, None, :].expand(-1, 256, -1))
    pre = c._normalized(th.baddbmm(c.biases[0], h, c.weights[0]), 0, slice(0, 4))
    assert th.allclose(pre.mean(-1), th.zeros(4, 256), atol=1e-5)
    assert th.allclose(pre.var(-1, unbiased=False), th.ones(4, 256), atol=1e-3)


def test_each_agents_gradients_include_its_norm_parameters_and_nothing_of_the_other_agent():
    c = critic(layer_norm=[False, True])
    translation, yaw = yaw_gradient_shares(c)
    assert len(yaw) == len(translation) == 2 * len(c.weights) + 2 * len(c.norm_gains)
    assert all(g.abs().max() > 0 for g in yaw[2 * len(c.weights) :])  # its gains and biases learn
    assert c.norm_gains[0].grad[:2].abs().max() == 0  # the plain agent's unused gains get nothing


def test_a_plain_critic_has_no_norm_parameters():
    assert len(critic().norm_gains) == 0
    assert set(critic().state_dict()) == set(critic(layer_norm=[False, False]).state_dict())


@pytest.mark.parametrize("option, kwarg, what", [("critic_layer_norm", "layer_norm", "layer-normalized critics"),
                                                  ("critic_advantage", "advantage", "advantage-decomposed critics")])
def test_bad_per_agent_critic_flags_are_named(option, kwarg, what):
    with pytest.raises(ValueError, match=rf"{kwarg} needs one flag per agent \(2\), got \[True\]"):
        MultiAgentCritic(OBS, ACT, **SLICES, net_arch=[32, 32], **{kwarg: [True]})
    with pytest.raises(ValueError, match=rf"{what} \({option}\) need batched_critics=True"):
        MultiAgentCritic(OBS, ACT, **SLICES, net_arch=[32, 32], batched=False, **{kwarg: [False, True]})
    env = gym.make("QuadrotorMARL-v0")
    with pytest.raises(ValueError, match=rf"{option} must be true, false or one of them per agent \(2\), got \[True, False, True\]"):
        MATD3("MlpPolicy", env, policy_kwargs={option: [True, False, True]}, **SMALL)
    with pytest.raises(ValueError, match=rf"{what} \({option}\) need batched_critics=True"):
        MATD3("MlpPolicy", env, policy_kwargs={option: True, "batched_critics": False}, **SMALL)


# ---- both --------------------------------------------------------------------------------------

@pytest.mark.parametrize("option", ["critic_advantage", "critic_layer_norm"])
def test_a_model_with_the_option_on_its_yaw_critic_trains_saves_and_loads(tmp_path, option):
    env = gym.make("QuadrotorMARL-v0")
    model = MATD3("MlpPolicy", env, policy_kwargs={"critic_net_arch": [32, 32], option: [False, True]}, n_steps=3, **SMALL)
    before = [p.detach().clone() for p in model.critic.parameters()]
    model.learn(150)
    assert all(not th.equal(p, q) for p, q in zip(model.critic.parameters(), before))  # V heads, gains included
    if option == "critic_layer_norm":  # the yaw heads' gains learn (rows 2, 3), more than weight decay moves them
        assert all((g[2:] - 1).abs().max() > 1e-3 for g in model.critic.norm_gains)
    assert all(not th.equal(t, p) for t, p in zip(model.critic_target.parameters(), model.critic.parameters()))  # Polyak, not a copy
    model.save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m")
    assert getattr(loaded.policy, option) == [False, True]
    obs, act = th.rand(8, env.observation_space.shape[0]) * 2 - 1, th.rand(8, 5) * 2 - 1
    assert th.equal(loaded.critic(obs, act), model.critic(obs, act))
    assert th.equal(loaded.critic_target(obs, act), model.critic_target(obs, act))


# ---- critic_action_penalty ---------------------------------------------------------------------

def test_the_action_slope_penalty_is_the_heads_mean_squared_slope_by_finite_differences():
    c = critic()
    s = th.rand(32, 5) * 2 - 1
    a = (th.rand(32, 3) * 2 - 1).requires_grad_(True)
    q = c(s, a)[1]  # the yaw agent's two heads
    penalty = action_gradient_penalty([q[0], q[1]], a, slice(2, 3))
    eps, expected = 1e-2, 0.0
    with th.no_grad():
        up, down = a.detach().clone(), a.detach().clone()
        up[:, 2] += eps
        down[:, 2] -= eps
        for k in range(2):  # central differences of each head along the yaw action alone
            expected += (((c(s, up)[1][k] - c(s, down)[1][k]) / (2 * eps)) ** 2).mean().item()
    assert penalty.item() == pytest.approx(expected, rel=2e-2)
    assert penalty.item() > 1e-4  # a fresh critic has a slope to penalize
    penalty.backward()  # the penalty's own gradient reaches the yaw heads' weights
    assert any(p.grad is not None and p.grad.abs().max() > 0 for p in c.parameters())


def small_marl(penalty=None):
    """A small MATD3 on the quadrotor, with ``critic_action_penalty`` given unless None."""
    option = {} if penalty is None else {"critic_action_penalty": penalty}
    return MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), policy_kwargs={"critic_net_arch": [32, 32]}, **option, **SMALL)


def yaw_slope(model, obs, act):
    a = act.clone().requires_grad_(True)
    return th.autograd.grad(model.critic(obs, a)[1].sum(), a)[0][:, 4].abs().mean().item()


def test_a_zero_penalty_trains_the_default_run_bit_for_bit_and_a_large_one_flattens_the_yaw_critic():
    runs = []
    for penalty in (None, 0.0, [0.0, 100.0]):
        runs.append(small_marl(penalty).learn(400))  # one at a time: each seeds the global generators at construction
    default, zero, large = runs
    assert all(th.equal(p, q) for p, q in zip(default.critic.parameters(), zero.critic.parameters()))
    obs, act = (th.as_tensor(x) for x in (default.replay_buffer.observations[:300, 0], default.replay_buffer.actions[:300, 0]))
    assert yaw_slope(large, obs, act) < 0.3 * yaw_slope(default, obs, act)
    assert "train/yaw/critic_action_penalty" in large.logger.name_to_value and "train/translation/critic_action_penalty" not in large.logger.name_to_value


def test_caps_td3_takes_the_penalty_on_its_one_critic():
    env = gym.make("QuadrotorSARL-v0")
    kwargs = dict(learning_starts=50, batch_size=16, seed=0, policy_kwargs={"net_arch": [32, 32]})
    plain = CAPSTD3("MlpPolicy", env, **kwargs).learn(400)
    flat = CAPSTD3("MlpPolicy", env, critic_action_penalty=100.0, **kwargs).learn(400)
    obs, act = (th.as_tensor(x) for x in (plain.replay_buffer.observations[:300, 0], plain.replay_buffer.actions[:300, 0]))

    def slope(m):
        a = act.clone().requires_grad_(True)
        return th.autograd.grad(m.critic(obs, a)[0].sum(), a)[0].abs().mean().item()

    assert slope(flat) < 0.3 * slope(plain)
    assert flat.logger.name_to_value["train/critic_action_penalty"] >= 0


@pytest.mark.parametrize("bad", [-0.1, [0.0], [0.0, float("nan")], "x"])
def test_bad_action_slope_penalties_are_refused_by_name(bad):
    with pytest.raises(ValueError, match=r"critic_action_penalty must be a number >= 0 or one per agent \(2\)"):
        small_marl(bad)
    with pytest.raises(ValueError, match="hyperparameter critic_action_penalty"):
        validation.check("hyperparameter", "critic_action_penalty", -0.1)
