"""critic_zoom: the critics also read chosen observation fields at a finer scale; the actors do not."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecFrameStack

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.zoom import ZoomExtractor, zoom_columns

SMALL = dict(learning_starts=50, batch_size=16, seed=0)
MARL_ZOOM = {"e_x": 10, "e_b1": 18}


def test_the_extractor_appends_the_clipped_finer_copy_of_its_columns():
    space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    obs = th.tensor([[0.01, -0.5, 0.2, -0.003], [0.3, 0.0, -0.08, 0.05]])
    out = ZoomExtractor(space, [(0, 10.0), (3, 18.0)])(obs)
    expected = th.cat([obs, th.tensor([[0.1, -0.054], [1.0, 0.9]])], dim=1)
    assert th.allclose(out, expected)
    assert th.equal(ZoomExtractor(space, [])(obs), obs)
    with pytest.raises(ValueError, match=r"zoom columns \[4\] lie outside the observation's 4 columns"):
        ZoomExtractor(space, [(4, 2.0)])


def test_field_names_resolve_to_the_envs_columns_and_bad_ones_are_named():
    env = gym.make("QuadrotorMARL-v0").unwrapped
    columns = env.observation_columns
    slices = {a.name: a.obs_slice for a in env.agents}
    assert columns["e_x"] == [0, 1, 2] and slices["translation"].start <= 0 < slices["translation"].stop
    assert slices["yaw"].start <= columns["e_b1"][0] < slices["yaw"].stop
    assert sorted(c for cols in columns.values() for c in cols) == list(range(env.observation_space.shape[0]))
    assert zoom_columns(MARL_ZOOM, columns) == [(0, 10.0), (1, 10.0), (2, 10.0), (columns["e_b1"][0], 18.0)]
    with pytest.raises(ValueError, match=r"unknown observation field\(s\) \['e_z'\]; this env has \["):
        MATD3("MlpPolicy", env, critic_zoom={"e_z": 10})
    with pytest.raises(ValueError, match=r"critic_zoom\['e_x'\] must be a positive number, got 0"):
        MATD3("MlpPolicy", env, critic_zoom={"e_x": 0})
    with pytest.raises(ValueError, match="critic_zoom needs an env that names its observation fields"):
        CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), critic_zoom={"e_x": 10})
    stacked = VecFrameStack(make_vec_env("QuadrotorMARL-v0"), 2)
    with pytest.raises(ValueError, match=r"fields name 21 observation columns but the model's observation has 42 \(frame stacking\?\)"):
        MATD3("MlpPolicy", stacked, critic_zoom={"e_x": 10})


@pytest.mark.parametrize("mode", ["ctde", "dtde"])
def test_each_head_reads_the_zoomed_columns_it_may_see(mode):
    """CTDE heads read every zoomed column, DTDE heads only their own agent's; a change of e_b1
    far below the flat observation's resolution moves the yaw critic through its zoomed copy."""
    env = gym.make("QuadrotorMARL-v0")
    model = MATD3("MlpPolicy", env, mode=mode, critic_zoom=MARL_ZOOM, policy_kwargs=dict(critic_net_arch=[32, 32]), **SMALL)
    eb1 = env.unwrapped.observation_columns["e_b1"][0]
    obs = th.zeros(2, env.observation_space.shape[0], requires_grad=True)
    q = model.critic(obs, th.zeros(2, 5))  # (agents, critics, B, 1)
    reads = [th.autograd.grad(q[i].sum(), obs, retain_graph=True)[0][0] != 0 for i in range(2)]
    translation_reads_e_b1, yaw_reads_e_x = bool(reads[0][eb1]), bool(reads[1][:3].any())
    assert (translation_reads_e_b1, yaw_reads_e_x) == ((True, True) if mode == "ctde" else (False, False))
    plain = MATD3("MlpPolicy", env, mode=mode, policy_kwargs=dict(critic_net_arch=[32, 32]), **SMALL)
    extra = model.critic.input_index.shape[1] - plain.critic.input_index.shape[1]
    assert extra == (4 if mode == "ctde" else 3)  # the widest head: translation reads e_x's three zoomed columns


def test_the_actors_are_the_papers_and_a_saved_model_keeps_its_zoom(tmp_path):
    env = gym.make("QuadrotorMARL-v0")
    kwargs = dict(policy_kwargs=dict(critic_net_arch=[32, 32]), **SMALL)
    zoomed, plain = MATD3("MlpPolicy", env, critic_zoom=MARL_ZOOM, **kwargs), MATD3("MlpPolicy", env, **kwargs)
    for p, q in zip(zoomed.actor.parameters(), plain.actor.parameters()):
        assert th.equal(p, q)
    zoomed.learn(120)
    zoomed.save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m")  # no env: the saved columns
    assert loaded.policy.critic_zoom == zoomed.policy.critic_zoom and len(loaded.policy.critic_zoom) == 4
    obs, act = th.rand(8, env.observation_space.shape[0]) * 2 - 1, th.rand(8, 5) * 2 - 1
    assert th.allclose(loaded.critic(obs, act), zoomed.critic(obs, act))
    sarl = CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), critic_zoom={"e_x": 10}, policy_kwargs=dict(net_arch=[32, 32]), **SMALL)
    assert isinstance(sarl.critic.features_extractor, ZoomExtractor) and not isinstance(sarl.actor.features_extractor, ZoomExtractor)
    assert sarl.critic.features_extractor.features_dim == sarl.observation_space.shape[0] + 3
    sarl.learn(120)
    sarl.save(tmp_path / "s")
    assert CAPSTD3.load(tmp_path / "s").policy.critic_zoom == [(0, 10.0), (1, 10.0), (2, 10.0)]


# ---- the actor path: each agent's first head ------------------------------------------------


@pytest.mark.parametrize("batched", [True, False])
def test_the_actor_path_gives_each_agents_first_head(batched):
    env = gym.make("QuadrotorMARL-v0")
    model = MATD3("MlpPolicy", env, policy_kwargs=dict(critic_net_arch=[32, 32], batched_critics=batched), **SMALL)
    obs, act = th.rand(8, env.observation_space.shape[0]) * 2 - 1, th.rand(2, 8, 5) * 2 - 1  # each agent its own joint action
    with th.no_grad():
        per_head = th.stack([model.critic(obs, act[i])[i] for i in range(2)])  # (agents, critics, B, 1)
        first = model.critic.agent_q1(obs, act)
    th.testing.assert_close(first, per_head[:, 0], rtol=1e-5, atol=1e-5)


def test_the_actor_loss_of_both_algorithms_is_minus_the_first_head():
    """With the regularizers off, the actor loss is -Q1 over the batch (TD3); MATD3's per agent,
    on the joint action whose own slice comes from the agent's actor."""
    for algo, env_id in ((MATD3, "QuadrotorMARL-v0"), (CAPSTD3, "QuadrotorSARL-v0")):
        arch = dict(critic_net_arch=[32, 32]) if algo is MATD3 else dict(net_arch=[32, 32])
        model = algo("MlpPolicy", gym.make(env_id), policy_kwargs=arch, lambda_t=0.0, lambda_s=0.0, lambda_m=0.0, **SMALL)
        model.learn(60)
        batch = model.replay_buffer.sample(16)
        with th.no_grad():
            loss, _ = model._actor_loss(batch)
            pi = model.actor(batch.observations)
            if algo is CAPSTD3:
                expected = -model.critic(batch.observations, pi)[0].mean()
            else:
                expected = 0.0
                for i, agent in enumerate(model.env.get_attr("agents")[0]):
                    joint = batch.actions.clone()
                    joint[:, agent.action_slice] = pi[:, agent.action_slice]
                    expected = expected - model.critic(batch.observations, joint)[i][0].mean()
        th.testing.assert_close(loss, th.as_tensor(expected), rtol=1e-5, atol=1e-5)
