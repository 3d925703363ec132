"""n-step returns (TD3's ``n_steps``) in the multi-agent buffer: equal to SB3's NStepReplayBuffer
for the joint reward, the same windows for each agent's, s_{t+1} kept for CAPS's L_T, and
one-step sampling left exactly as it was."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer

OBS, ACT = spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,))


def _filled(n_envs: int, size: int, fill: int, n_steps: int, gamma: float = 0.9, agent_gamma: list[float] | None = None):
    """SB3's n-step buffer and ours, given the same transitions: about 10 % terminations and 10 %
    time-outs, and per-agent rewards that differ from the joint one and from each other."""
    rng = np.random.default_rng(n_envs * 1000 + fill)
    sb3 = NStepReplayBuffer(size, OBS, ACT, n_envs=n_envs, n_steps=n_steps, gamma=gamma)
    ours = MultiAgentReplayBuffer(size, OBS, ACT, n_envs=n_envs, n_steps=n_steps, gamma=gamma, n_agents=2, agent_gamma=agent_gamma)
    for _ in range(fill):
        obs, next_obs = rng.normal(size=(2, n_envs, 3)).astype(np.float32)
        action = rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32)
        reward = rng.normal(size=n_envs).astype(np.float32)
        terminated, truncated = rng.random(n_envs) < 0.1, rng.random(n_envs) < 0.1
        infos = [{"TimeLimit.truncated": bool(truncated[k] and not terminated[k]), "agent_rewards": rng.normal(size=2)} for k in range(n_envs)]
        for buffer in (sb3, ours):
            buffer.add(obs, next_obs, action, reward, terminated | truncated, infos)
    return sb3, ours, rng


def _reference_return(buffer: ReplayBuffer, values: np.ndarray, t: int, env: int, n_steps: int, gamma: float) -> tuple[np.ndarray, int]:
    """The n-step sum by a plain loop: stop after a transition that ends an episode or is the newest."""
    total, k = np.zeros(values.shape[2:]), 0
    for j in range(n_steps):
        row = (t + j) % buffer.buffer_size
        total += gamma ** j * values[row, env]
        k = j + 1
        if buffer.dones[row, env] or buffer.timeouts[row, env] or row == (buffer.pos - 1) % buffer.buffer_size:
            break
    return total, k


@pytest.mark.parametrize("n_envs, size, fill", [(1, 50, 37), (2, 40, 95), (1, 30, 30)])  # part-full, wrapped twice, just full
def test_n_step_samples_equal_sb3s_and_each_agent_gets_its_own_return(n_envs, size, fill):
    sb3, ours, rng = _filled(n_envs, size, fill, n_steps=4)
    rows = sb3.buffer_size if sb3.full else sb3.pos
    batch_inds = rng.integers(0, rows, 256)
    np.random.seed(3)
    theirs = sb3._get_samples(batch_inds)
    np.random.seed(3)
    mine = ours._get_samples(batch_inds)
    for name in ("observations", "actions", "next_observations", "dones", "rewards", "discounts"):
        assert th.equal(getattr(theirs, name), getattr(mine, name)), name
    np.random.seed(3)
    env_indices = np.random.randint(0, n_envs, size=batch_inds.shape)
    shortened = 0
    for i, (t, e) in enumerate(zip(batch_inds, env_indices)):
        expected, k = _reference_return(ours, ours.agent_rewards, t, e, 4, 0.9)
        np.testing.assert_allclose(mine.agent_rewards[i].numpy(), expected, rtol=1e-5, atol=1e-6)
        assert mine.discounts[i, 0].item() == pytest.approx(0.9 ** k)
        shortened += k < 4
        assert th.equal(mine.step_next_observations[i], th.as_tensor(ours.next_observations[t, e]))  # s_{t+1}, for L_T
    assert 0 < shortened < len(batch_inds)  # episode ends cut some windows, not all


def test_one_step_sampling_is_sb3s_replay_buffer_sampling():
    _, ours, rng = _filled(1, 50, 40, n_steps=1)
    plain = ReplayBuffer(50, OBS, ACT)
    plain.__dict__.update({k: v for k, v in ours.__dict__.items() if k in plain.__dict__})
    batch_inds = rng.integers(0, 40, 64)
    np.random.seed(5)
    theirs = plain._get_samples(batch_inds)
    np.random.seed(5)
    mine = ours._get_samples(batch_inds)
    for name in theirs._fields:
        assert (getattr(theirs, name) is None and getattr(mine, name) is None) or th.equal(getattr(theirs, name), getattr(mine, name)), name
    assert mine.step_next_observations is None  # next_observations is s_{t+1} already


@pytest.mark.parametrize("n_steps", [1, 4])
def test_with_agent_gamma_each_agent_is_discounted_at_its_own_gamma_and_the_joint_reward_at_gamma(n_steps):
    sb3, ours, rng = _filled(2, 40, 95, n_steps=n_steps, agent_gamma=[0.8, 0.5])
    batch_inds = rng.integers(0, ours.buffer_size, 256)  # full: 20 rows of 2 envs
    np.random.seed(3)
    mine = ours._get_samples(batch_inds)
    np.random.seed(3)
    env_indices = np.random.randint(0, 2, size=batch_inds.shape)
    lengths = []
    for i, (t, e) in enumerate(zip(batch_inds, env_indices)):
        for agent, g in enumerate((0.8, 0.5)):
            expected, k = _reference_return(ours, ours.agent_rewards[..., agent : agent + 1], t, e, n_steps, g)
            np.testing.assert_allclose(mine.agent_rewards[i, agent].item(), expected[0], rtol=1e-5, atol=1e-6)
            assert mine.agent_discounts[i, agent].item() == pytest.approx(g ** k)
        joint, k = _reference_return(ours, ours.rewards[..., None], t, e, n_steps, 0.9)
        np.testing.assert_allclose(mine.rewards[i, 0].item(), joint[0], rtol=1e-5, atol=1e-6)
        assert mine.discounts[i, 0].item() == pytest.approx(0.9 ** k)
        lengths.append(k)
    assert len(set(lengths)) == min(n_steps, 4)  # windows of every length were checked
    with pytest.raises(ValueError, match=r"agent_gamma must be one discount in \(0, 1\] per agent \(2\)"):
        MultiAgentReplayBuffer(10, OBS, ACT, n_agents=2, agent_gamma=[0.9])


def test_bad_n_step_settings_are_refused():
    with pytest.raises(ValueError, match="n_steps must be an integer >= 1"):
        MultiAgentReplayBuffer(10, OBS, ACT, n_steps=0)
    with pytest.raises(ValueError, match="next observation s_{t\\+1}"):  # SB3's buffer drops s_{t+1}, which L_T needs
        CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), n_steps=3, replay_buffer_class=NStepReplayBuffer,
                replay_buffer_kwargs={"n_steps": 3})


@pytest.mark.parametrize("algo, env_id", [(MATD3, "QuadrotorMARL-v0"), (CAPSTD3, "QuadrotorSARL-v0")])
def test_with_n_step_returns_the_critics_bootstrap_from_s_t_plus_n_and_l_t_reads_s_t_plus_1(algo, env_id):
    model = algo("MlpPolicy", gym.make(env_id), n_steps=3, learning_starts=150, seed=0, lambda_s=0.0, lambda_m=0.0,
                 policy_kwargs=dict(critic_net_arch=[32, 32]) if algo is MATD3 else dict(net_arch=[32, 32]))
    model.learn(200)
    buffer = model.replay_buffer
    assert isinstance(buffer, MultiAgentReplayBuffer) and buffer.n_steps == 3 and buffer.gamma == model.gamma
    np.random.seed(0)
    batch_inds = np.random.randint(0, buffer.pos, 64)
    np.random.seed(1)
    batch = buffer._get_samples(batch_inds)
    assert th.equal(batch.step_next_observations, th.as_tensor(buffer.next_observations[batch_inds, 0]))
    assert not th.equal(batch.next_observations, batch.step_next_observations)
    assert th.equal(model._temporal_next(batch), batch.step_next_observations)
    with th.no_grad():
        gap = (model.actor(batch.observations) - model.actor(batch.step_next_observations)) ** 2
    _, logs = model._actor_loss(batch)
    name = "train/caps_temporal" if algo is CAPSTD3 else "train/translation/caps_temporal"
    expected = gap.mean() if algo is CAPSTD3 else gap[:, :4].mean()
    assert logs[name] == pytest.approx(expected.item(), rel=1e-5)  # L_T of s_t and s_{t+1}, not s_{t+3}
