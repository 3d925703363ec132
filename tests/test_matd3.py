"""MATD3: per-agent actors and critics over the joint-action env."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.env_util import make_vec_env
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_quadmarl import MATD3
from sb3_quadmarl.envs import AgentSpec

OFF = dict(lambda_t=0.0, lambda_s=0.0, lambda_m=0.0)


class SumTarget(gym.Env):
    """Cooperative toy task: both agents see a target t and own one action each; the shared
    reward 1 - |a1 + a2 - t| needs both, since |t| reaches 1.6 while each |a_i| <= 1. The target
    holds for an episode of ``HORIZON`` steps that ends in a time-out (truncated, not
    terminated), so the critics must discount and bootstrap across steps and across the time-out."""

    HORIZON = 5
    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    agents = (
        AgentSpec("first", slice(0, 1), slice(0, 1), np.zeros(1)),
        AgentSpec("second", slice(1, 2), slice(1, 2), np.zeros(1)),
    )

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t, self._k = self.np_random.uniform(-1.6, 1.6), 0
        return np.full(2, self._t / 2, np.float32), {}

    def step(self, action):
        self._k += 1
        r = 1.0 - abs(float(action[0] + action[1]) - self._t)
        return np.full(2, self._t / 2, np.float32), r, False, self._k >= self.HORIZON, {"agent_rewards": np.array([r, r])}


def test_one_agent_is_bit_identical_to_sb3_td3():
    kw = dict(learning_starts=100, seed=2, batch_size=64)
    stock = TD3("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(net_arch=[32, 32]), **kw).learn(600)
    ours = MATD3(
        "MlpPolicy", gym.make("Pendulum-v1"), **OFF, **kw,
        policy_kwargs=dict(actor_net_archs=[[32, 32]], critic_net_arch=[32, 32], optimizer_class=th.optim.Adam, batched_critics=False),
    ).learn(600)
    a, b = stock.policy.state_dict(), ours.policy.state_dict()
    assert len(a) == len(b) and all(th.equal(x, y) for x, y in zip(a.values(), b.values()))


def _model(mode="ctde", batched=True, env_id="QuadrotorMARL-v0", **kw):
    model = MATD3("MlpPolicy", gym.make(env_id), mode=mode, learning_starts=200, seed=0, policy_kwargs=dict(batched_critics=batched), **kw)
    model.learn(200)  # fill the buffer
    return model


@pytest.fixture(scope="module")
def ctde():
    return _model("ctde")


@pytest.fixture(scope="module")
def dtde():
    return _model("dtde")


def test_agents_come_from_the_env_spec(ctde):
    assert ctde.agent_names == ["translation", "yaw"]
    assert ctde.policy.obs_slices == [(0, 15), (15, 21)] and ctde.policy.action_slices == [(0, 4), (4, 5)]
    nets = [ctde.actor.agent_network(i) for i in range(2)]
    assert [nets[0][0].in_features, nets[0][0].out_features, nets[1][0].in_features, nets[1][0].out_features] == [15, 16, 6, 8]
    np.testing.assert_allclose(ctde.nominal_action_scaled, [-0.14004767, 0, 0, 0, 0], atol=1e-6)  # (mg, 0, 0, 0) and 0


def _q(model, obs, actions):
    with th.no_grad():
        return model.critic(th.as_tensor(obs), th.as_tensor(actions))  # (agents, critics, B, 1)


@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_critic_inputs_are_centralized_only_in_ctde(mode, ctde, dtde):
    model = ctde if mode == "ctde" else dtde
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (32, 21)).astype(np.float32)
    act = rng.uniform(-1, 1, (32, 5)).astype(np.float32)
    base = _q(model, obs, act)
    other_obs, other_act = obs.copy(), act.copy()
    other_obs[:, 15:], other_act[:, 4:] = rng.uniform(-1, 1, (32, 6)), rng.uniform(-1, 1, (32, 1))  # yaw agent's part
    changed = _q(model, other_obs, other_act)
    assert not th.allclose(base[1], changed[1])  # the yaw critic sees its own part
    if mode == "ctde":
        assert not th.allclose(base[0], changed[0])  # centralized: translation critic sees it too
    else:
        assert th.equal(base[0], changed[0])  # independent: it does not


@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_batched_critics_equal_unbatched(mode):
    fast, slow = _model(mode, batched=True), _model(mode, batched=False)
    batch = fast.replay_buffer.sample(64)
    q_fast = fast.critic(batch.observations, batch.actions)
    q_slow = slow.critic(batch.observations, batch.actions)
    th.testing.assert_close(q_fast, q_slow, rtol=1e-5, atol=1e-5)
    th.manual_seed(0)
    loss_fast, _ = fast._critic_loss(batch)
    th.manual_seed(0)
    loss_slow, _ = slow._critic_loss(batch)
    th.testing.assert_close(loss_fast, loss_slow, rtol=1e-5, atol=1e-6)
    th.manual_seed(1)
    a_fast, _ = fast._actor_loss(batch)
    th.manual_seed(1)
    a_slow, _ = slow._actor_loss(batch)
    th.testing.assert_close(a_fast, a_slow, rtol=1e-5, atol=1e-6)
    a_fast.backward()
    a_slow.backward()
    for p, q in zip(fast.actor.parameters(), slow.actor.parameters()):
        th.testing.assert_close(p.grad, q.grad, rtol=1e-4, atol=1e-6)


def test_agent_rewards_reach_their_own_critic(ctde):
    batch = ctde.replay_buffer.sample(64)
    changed = batch._replace(agent_rewards=batch.agent_rewards + th.tensor([0.0, 5.0]))
    th.manual_seed(0)
    _, logs = ctde._critic_loss(batch)
    th.manual_seed(0)
    _, logs_changed = ctde._critic_loss(changed)
    assert logs["train/translation/critic_loss"] == logs_changed["train/translation/critic_loss"]
    assert logs["train/yaw/critic_loss"] != logs_changed["train/yaw/critic_loss"]


def test_buffer_stores_the_env_agent_rewards(ctde):
    buf = ctde.replay_buffer
    n = buf.pos
    np.testing.assert_allclose(buf.agent_rewards[:n, 0].mean(axis=1), buf.rewards[:n, 0], atol=1e-6)  # reward = mean(r1, r2)
    assert not np.allclose(buf.agent_rewards[:n, 0, 0], buf.agent_rewards[:n, 0, 1])


@pytest.mark.parametrize("j", [0, 1])
def test_an_agents_loss_never_reaches_the_other_actor(ctde, j):
    batch = ctde.replay_buffer.sample(64)
    ctde.actor.optimizer.zero_grad(set_to_none=True)
    losses, _ = ctde._agent_actor_losses(batch)
    losses[j].backward()
    own, other = ctde.actor.agent_network(j), ctde.actor.agent_network(1 - j)
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in own.parameters())
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in other.parameters())
    assert all(p.grad is None for p in ctde.critic.parameters())  # the actor step does not train the critic


def test_bad_configurations_are_refused():
    env = gym.make("QuadrotorMARL-v0")
    with pytest.raises(ValueError, match="mode"):
        MATD3("MlpPolicy", env, mode="central")
    with pytest.raises(ValueError, match="lambda_m"):
        MATD3("MlpPolicy", env, lambda_m=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="optimize_memory_usage"):  # n-step returns need every s_{t+1}
        MATD3("MlpPolicy", env, n_steps=3, optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False})


def test_predict_save_load_and_agent_actors(tmp_path, ctde):
    obs = np.stack([ctde.observation_space.sample() for _ in range(8)])
    joint, _ = ctde.predict(obs, deterministic=True)
    assert joint.shape == (8, 5)
    for i, (name, o, a) in enumerate(zip(ctde.agent_names, ctde.policy.obs_slices, ctde.policy.action_slices)):
        actor = ctde.agent_actor(name)
        with th.no_grad():
            np.testing.assert_allclose(actor(th.as_tensor(obs[:, o[0] : o[1]])).numpy(), joint[:, a[0] : a[1]], atol=1e-6)
    ctde.lambda_m = [0.4, 0.1]
    ctde.save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m", env=gym.make("QuadrotorMARL-v0"))
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], joint)
    assert loaded.mode == "ctde" and loaded.agent_names == ctde.agent_names and loaded.lambda_m == [0.4, 0.1]
    assert loaded._caps_groups()[1].lambda_m == 0.1
    np.testing.assert_array_equal(loaded.nominal_action_scaled, ctde.nominal_action_scaled)
    loaded.learn(50, reset_num_timesteps=False)
    ctde.lambda_m = 0.4


def test_vec_env_and_callbacks(tmp_path):
    venv = make_vec_env("QuadrotorMARL-v0", n_envs=2, seed=0)
    model = MATD3("MlpPolicy", venv, mode="dtde", learning_starts=50, seed=0, train_freq=2)
    model.learn(150, callback=CheckpointCallback(save_freq=40, save_path=str(tmp_path)), progress_bar=True)
    assert any(tmp_path.iterdir())


@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_quadrotor_run_logs_per_agent_terms(tmp_path, mode):
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mode=mode, learning_starts=100, seed=0, tensorboard_log=str(tmp_path))
    model.learn(500, log_interval=1)
    (run,) = list(tmp_path.iterdir())
    assert run.name == "MATD3_1"
    acc = EventAccumulator(str(run))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    expected = {f"train/{agent}/{term}" for agent in ("translation", "yaw") for term in ("actor_loss", "critic_loss", "caps_temporal", "caps_spatial", "caps_magnitude")}
    expected |= {"rollout/translation/ep_rew_mean", "rollout/yaw/ep_rew_mean", "train/actor_loss", "train/critic_loss", "train/learning_rate"}
    assert expected <= tags, expected - tags


@pytest.mark.slow
@pytest.mark.parametrize("n_steps", [1, 3])
def test_learns_a_cooperative_toy_task_quickly(n_steps):
    env = SumTarget()
    model = MATD3(
        "MlpPolicy", env, learning_rate=1e-3, learning_starts=300, batch_size=128, seed=0, n_steps=n_steps, **OFF,
        policy_kwargs=dict(actor_net_archs=[[32, 32], [32, 32]], critic_net_arch=[64, 64]),
    )
    def miss(model):
        rng = np.random.default_rng(1)
        t = rng.uniform(-1.6, 1.6, 200)
        a, _ = model.predict(np.stack([t / 2, t / 2], axis=1).astype(np.float32), deterministic=True)
        return np.abs(a.sum(axis=1) - t).mean(), a
    before, _ = miss(model)
    model.learn(3000)
    after, actions = miss(model)
    assert after < 0.15 and after < before / 3
    assert np.abs(actions).max(axis=0).min() > 0.5  # both agents contribute
    buf = model.replay_buffer  # every 5th transition ends its episode by a time-out: it bootstraps (done * (1 - timeout) = 0)
    n = buf.pos
    assert np.array_equal(buf.dones[:n], buf.timeouts[:n].astype(buf.dones.dtype))
    assert np.array_equal(np.flatnonzero(buf.timeouts[:n, 0]), np.arange(SumTarget.HORIZON - 1, n, SumTarget.HORIZON))
    # the values bootstrap across the time-outs. The observation does not show the step, so a critic
    # that stopped at the time-out would learn the mean return-to-go of the 5 steps, (5+4+3+2+1)/5 r <= 3;
    # bootstrapped, Q climbs toward r / (1 - gamma) ~ 100 r (about 5 after these 3000 steps)
    obs = th.as_tensor(np.array([[0.4, 0.4]], np.float32))
    with th.no_grad():
        q = model.critic(obs, model.actor(obs))
    assert float(q.min()) > 4.0, q.flatten()


@pytest.mark.parametrize("batched", [True, False])
def test_gradient_clipping_is_per_agent(batched):
    model = _model("ctde", batched=batched, max_grad_norm=1e-3)
    batch = model.replay_buffer.sample(64)
    for module, loss_fn in ((model.critic, model._critic_loss), (model.actor, model._actor_loss)):
        loss, _ = loss_fn(batch)
        model._optimize(module, 1e3 * loss)  # the optimizer step leaves the (clipped) gradients in place
        norms = [th.linalg.vector_norm(th.stack([th.linalg.vector_norm(g) for g in grads])).item() for grads in module.agent_grads()]
        assert norms == pytest.approx([1e-3, 1e-3], rel=1e-3)  # each agent on its own, not jointly


# ---- agent_gamma: one discount per agent ------------------------------------------------------

def _quad(**kwargs) -> MATD3:
    return MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), seed=0, learning_starts=100, batch_size=32, n_steps=3,
                 policy_kwargs=dict(critic_net_arch=[32, 32]), **kwargs)


def test_with_agent_gamma_each_agents_critic_bootstraps_at_its_own_discount():
    model = _quad(agent_gamma=[0.99, 0.9])
    model.learn(200)
    np.random.seed(0)
    batch = model.replay_buffer.sample(64)
    th.manual_seed(1)
    _, logs = model._critic_loss(batch)
    th.manual_seed(1)  # the same target-smoothing noise
    with th.no_grad():
        next_q = model.critic_target(batch.next_observations, model._smoothed_next_actions(batch)).min(dim=1).values  # (N, B, 1)
        q = model.critic(batch.observations, batch.actions)
    lengths = np.round(np.log(batch.discounts.numpy()[:, 0]) / np.log(0.99)).astype(int)
    assert lengths.max() == 3
    for i, (name, g) in enumerate(zip(model.agent_names, (0.99, 0.9))):
        np.testing.assert_allclose(batch.agent_discounts[:, i].numpy(), g ** lengths, rtol=1e-5)
        target = batch.agent_rewards[:, i : i + 1] + (1 - batch.dones) * g ** th.as_tensor(lengths[:, None], dtype=th.float32) * next_q[i]
        expected = sum(th.nn.functional.mse_loss(q[i, k], target) for k in range(2))
        assert logs[f"train/{name}/critic_loss"] == pytest.approx(expected.item(), rel=1e-5)
    assert model.agent_gammas() == [0.99, 0.9]


def test_agent_gamma_equal_to_gamma_trains_the_default_run_bit_for_bit():
    runs = []
    for agent_gamma in (None, [0.99, 0.99]):
        model = _quad(agent_gamma=agent_gamma)
        model.learn(300)
        runs.append(th.cat([p.detach().flatten() for p in model.policy.parameters()]))
    assert th.equal(*runs)


def test_a_bad_agent_gamma_is_refused_by_name():
    for bad in ([0.99], [0.99, 0.0], [0.99, 1.5], [0.99, float("nan")], 0.98):
        with pytest.raises(ValueError, match="agent_gamma must be"):
            _quad(agent_gamma=bad)
