"""The recipes' own code paths against values derived by hand: the n-step TD target of CAPS-TD3,
the sign of its CAPS penalty, the mirrored n-step batch and the multi-env agent rewards."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer

SMALL = dict(learning_starts=100, batch_size=32, seed=0)


def _clean_rows(buffer, n: int) -> np.ndarray:
    """Rows t of env 0 whose n-step window t..t+n-1 holds no episode end and is stored whole."""
    newest = buffer.pos - 1
    ends = buffer.dones[:, 0].astype(bool) | buffer.timeouts[:, 0].astype(bool)
    return np.array([t for t in range(newest - n + 1) if not ends[t : t + n].any()])


def test_a_three_step_caps_td3_batch_bootstraps_at_gamma_cubed():
    gamma = 0.9
    model = CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), n_steps=3, gamma=gamma, target_policy_noise=0.0,
                    policy_kwargs=dict(net_arch=[16, 16]), **SMALL)
    model.learn(300)
    buffer = model.replay_buffer
    rows = _clean_rows(buffer, 3)[:48]
    batch = buffer._get_samples(rows)
    r = buffer.rewards[:, 0]
    y_reward = r[rows] + gamma * r[rows + 1] + gamma**2 * r[rows + 2]  # the window's rewards, by hand
    s_next = th.as_tensor(buffer.next_observations[rows + 2, 0])
    with th.no_grad():
        q_next = th.cat(model.critic_target(s_next, model.actor_target(s_next)), dim=1).min(dim=1, keepdim=True)[0]
        y = th.as_tensor(y_reward[:, None]) + gamma**3 * q_next  # no episode ends inside: (1 - d) = 1
        q = model.critic(th.as_tensor(buffer.observations[rows, 0]), th.as_tensor(buffer.actions[rows, 0]))
        expected = sum(((qk - y) ** 2).mean() for qk in q)
        loss, _ = model._critic_loss(batch)
    assert th.allclose(loss, expected.float(), rtol=1e-5)


def test_the_caps_penalty_is_added_to_the_actor_loss():
    """With L_M alone weighted (L_T, L_S off), the actor loss is -Q1(s, pi(s)) + lambda_m mean (pi(s) - a_bar)^2."""
    model = CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), lambda_t=0.0, lambda_s=0.0, lambda_m=0.5,
                    policy_kwargs=dict(net_arch=[16, 16]), **SMALL)
    model.learn(150)
    batch = model.replay_buffer.sample(64)
    with th.no_grad():
        pi = model.actor(batch.observations)
        a_bar = th.as_tensor(model.nominal_action_scaled, dtype=th.float32)
        expected = -model.critic.q1_forward(batch.observations, pi).mean() + 0.5 * ((pi - a_bar) ** 2).mean()
        loss, logs = model._actor_loss(batch)
    assert logs["train/caps_magnitude"] > 0
    assert th.allclose(loss, expected, rtol=1e-5, atol=1e-6)


def test_a_mirrored_n_step_batch_mirrors_s_t_s_t1_and_the_bootstrap_state_alike():
    env = gym.make("QuadrotorMARL-v0")
    model = MATD3("MlpPolicy", env, n_steps=3, mirror_batch=1.0, policy_kwargs=dict(critic_net_arch=[32, 32]), **SMALL)
    model.learn(150)
    (joint,) = [s for s in env.unwrapped.symmetries if set(s.agents) == {"translation", "yaw"}]
    batch = model.replay_buffer.sample(64)
    mirrored = model._prepare_batch(batch)

    def mirror(x: th.Tensor) -> np.ndarray:
        return x.numpy()[:, joint.obs_index] * joint.obs_sign

    for name in ("observations", "step_next_observations", "next_observations"):
        np.testing.assert_allclose(getattr(mirrored, name).numpy(), mirror(getattr(batch, name)), atol=1e-7, err_msg=name)
    np.testing.assert_allclose(mirrored.actions.numpy(), batch.actions.numpy()[:, joint.action_index] * joint.action_sign, atol=1e-7)
    assert not np.allclose(mirrored.step_next_observations.numpy(), batch.step_next_observations.numpy())


@pytest.mark.parametrize("n_steps", [1, 3])
def test_each_env_columns_agent_rewards_come_with_its_own_transitions(n_steps):
    """Two envs whose agent rewards differ: each sample's rewards are those its observation was stored with."""
    obs_space, act_space = spaces.Box(-np.inf, np.inf, (2,)), spaces.Box(-1, 1, (1,))
    buffer = MultiAgentReplayBuffer(64, obs_space, act_space, n_envs=2, n_agents=2, n_steps=n_steps, gamma=0.0)
    for t in range(60):
        tag = np.array([[t, 0.0], [t, 1.0]], dtype=np.float32)  # (row, env column) in the observation
        infos = [{"agent_rewards": [t + 100.0 * k, -(t + 100.0 * k)]} for k in range(2)]
        buffer.add(tag, tag, np.zeros((2, 1), np.float32), np.zeros(2, np.float32), np.zeros(2), infos)
    np.random.seed(0)
    batch = buffer.sample(256)
    obs, rewards = batch.observations.numpy(), batch.agent_rewards.numpy()
    assert set(obs[:, 1]) == {0.0, 1.0}  # both env columns are drawn
    np.testing.assert_allclose(rewards[:, 0], obs[:, 0] + 100.0 * obs[:, 1])  # gamma 0: the step's own reward
    np.testing.assert_allclose(rewards[:, 1], -rewards[:, 0])
