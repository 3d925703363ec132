"""``replay_focus``: a share of every batch drawn from the transitions whose observation field
exceeds a threshold, each sample still the stored transition with its own rewards and n-step
window; bad settings named."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer

OBS, ACT = spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,))


def _filled(n_envs: int, size: int, fill: int, n_steps: int, **focus):
    """A buffer whose column 1 exceeds 0.95 in magnitude on about 5 % of the transitions."""
    rng = np.random.default_rng(7 + n_envs)
    buffer = MultiAgentReplayBuffer(size, OBS, ACT, n_envs=n_envs, n_steps=n_steps, gamma=0.9, n_agents=2, **focus)
    for _ in range(fill):
        obs, next_obs = rng.uniform(-1, 1, (2, n_envs, 3)).astype(np.float32)
        action = rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32)
        done = rng.random(n_envs) < 0.1
        infos = [{"agent_rewards": rng.normal(size=2)} for _ in range(n_envs)]
        buffer.add(obs, next_obs, action, rng.normal(size=n_envs).astype(np.float32), done, infos)
    return buffer


@pytest.mark.parametrize("n_envs, n_steps", [(1, 1), (2, 3)])
def test_the_focus_share_of_each_batch_is_marked_and_every_sample_is_a_stored_transition(n_envs, n_steps):
    buffer = _filled(n_envs, 400, 300, n_steps, focus_columns=[1], focus_above=0.95, focus_fraction=0.25)
    upper = buffer.buffer_size if buffer.full else buffer.pos  # 2 envs: 200 rows, wrapped
    stored = buffer.observations[:upper]
    natural = (np.abs(stored[..., 1]) > 0.95).mean()
    assert 0.02 < natural < 0.1
    np.testing.assert_array_equal(buffer.focus[:upper], np.abs(stored[..., 1]) > 0.95)
    np.random.seed(0)
    batch = buffer.sample(400)
    marked = batch.observations[:, 1].abs() > 0.95
    assert marked[:100].all()  # round(0.25 * 400) drawn from the focus
    assert 0.0 < marked[100:].float().mean() < 0.15  # the rest uniform, at the natural rate
    # each sample is one stored (row, env) transition: find it by its observation, then check the rest against it
    flat_obs = stored.reshape(-1, 3)
    for i in range(len(batch.observations)):
        k = int(np.flatnonzero((flat_obs == batch.observations[i].numpy()).all(axis=1))[0])
        row, env = divmod(k, n_envs)
        assert th.equal(batch.actions[i], th.as_tensor(buffer.actions[row, env]))
        assert th.equal(batch.step_next_observations[i], th.as_tensor(buffer.next_observations[row, env]))
        if n_steps == 1:
            assert batch.agent_rewards[i].tolist() == pytest.approx(buffer.agent_rewards[row, env].tolist())
            assert batch.rewards[i, 0].item() == pytest.approx(float(buffer.rewards[row, env]))
            assert batch.discounts[i, 0].item() == pytest.approx(0.9)


def test_without_focus_transitions_the_batch_is_uniform_and_a_buffer_without_focus_samples_as_before():
    buffer = _filled(1, 100, 80, 1, focus_columns=[1], focus_above=2.0, focus_fraction=0.5)  # nothing exceeds 2
    assert not buffer.focus.any()
    np.random.seed(4)
    batch = buffer.sample(64)
    np.random.seed(4)
    rows = np.random.randint(0, 80, size=64)
    assert th.equal(batch.observations, th.as_tensor(buffer.observations[rows, 0]))
    plain = _filled(1, 100, 80, 1)
    np.random.seed(4)
    again = plain.sample(64)
    np.random.seed(4)
    assert th.equal(again.observations, th.as_tensor(plain.observations[np.random.randint(0, 80, size=64), 0]))
    assert again.discounts is None  # SB3's one-step path


def test_bad_focus_settings_are_refused():
    with pytest.raises(ValueError, match="focus_columns must name columns"):
        MultiAgentReplayBuffer(10, OBS, ACT, focus_columns=[3], focus_fraction=0.5)
    with pytest.raises(ValueError, match="focus_fraction must be a fraction in \\(0, 1\\]"):
        MultiAgentReplayBuffer(10, OBS, ACT, focus_columns=[0], focus_fraction=0.0)
    with pytest.raises(ValueError, match="focus_above must be a finite number"):
        MultiAgentReplayBuffer(10, OBS, ACT, focus_columns=[0], focus_above=float("nan"), focus_fraction=0.5)
    with pytest.raises(ValueError, match="optimize_memory_usage=False"):
        MultiAgentReplayBuffer(10, OBS, ACT, focus_columns=[0], focus_fraction=0.5, optimize_memory_usage=True, handle_timeout_termination=False)
    env = gym.make("QuadrotorMARL-v0")
    with pytest.raises(ValueError, match=r"replay_focus: unknown observation field\(s\) \['e_yaw'\]; this env has \["):
        MATD3("MlpPolicy", env, replay_focus={"field": "e_yaw", "above": 0.05, "fraction": 0.25})
    with pytest.raises(ValueError, match="replay_focus field must be one observation field's name, got \\['e_b1'\\]"):
        MATD3("MlpPolicy", env, replay_focus={"field": ["e_b1"], "above": 0.05, "fraction": 0.25})
    with pytest.raises(ValueError, match="missing \\['fraction'\\]"):
        MATD3("MlpPolicy", env, replay_focus={"field": "e_b1", "above": 0.05})
    with pytest.raises(ValueError, match="replay_focus needs a MultiAgentReplayBuffer, got ReplayBuffer"):
        CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), replay_focus={"field": "e_x", "above": 0.1, "fraction": 0.2}, replay_buffer_class=ReplayBuffer)
    with pytest.raises(ValueError, match="names its observation fields"):
        CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), replay_focus={"field": "x", "above": 0.1, "fraction": 0.2}, nominal_action=[0.0])


@pytest.mark.parametrize("algo, env_id", [(MATD3, "QuadrotorMARL-v0"), (CAPSTD3, "QuadrotorSARL-v0")])
def test_replay_focus_names_the_fields_columns_and_survives_save_and_load(algo, env_id, tmp_path):
    env = gym.make(env_id)
    columns = env.unwrapped.observation_columns
    field = "e_b1" if algo is MATD3 else "e_x"
    model = algo("MlpPolicy", env, replay_focus={"field": field, "above": 0.05, "fraction": 0.25}, learning_starts=64, batch_size=32, seed=0,
                 policy_kwargs=dict(critic_net_arch=[16, 16]) if algo is MATD3 else dict(net_arch=[16, 16]))
    model.learn(100)
    buffer = model.replay_buffer
    assert isinstance(buffer, MultiAgentReplayBuffer) and buffer.focus_columns == tuple(columns[field])
    np.testing.assert_array_equal(buffer.focus[:buffer.pos, 0], (np.abs(buffer.observations[:buffer.pos, 0][:, columns[field]]) > 0.05).any(axis=1))
    model.save(tmp_path / "m")
    loaded = algo.load(tmp_path / "m", env=env)
    assert loaded.replay_focus == model.replay_focus and loaded.replay_buffer.focus_columns == buffer.focus_columns
