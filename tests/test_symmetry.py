"""Mirror symmetries of the MARL env and the symmetry term L_sym that reads them."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from scipy.spatial.transform import Rotation
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

from sb3_quadmarl import MATD3, CAPSTD3
from sb3_quadmarl.common.regularizers import MirrorMap, distance
from sb3_quadmarl.envs.observation_builder import goal_frame
from sb3_quadmarl.envs.symmetry import mirror_state

SYMMETRIES = gym.make("QuadrotorMARL-v0").unwrapped.symmetries
SMALL = dict(learning_starts=200, batch_size=64, seed=0, policy_kwargs=dict(critic_net_arch=[64, 64]))


def _agent_columns(env, names):
    return {a.name: (a.obs_slice, a.action_slice) for a in env.agents if a.name in names}


@pytest.mark.parametrize("sym", SYMMETRIES, ids=lambda s: s.name)
def test_each_mirror_maps_the_flight_onto_itself_for_the_agents_it_names(sym):
    """Fly a start and its physical mirror image with mirrored actions: the observations of the
    agents the mirror holds for map by its signed permutation at every step, their rewards are
    equal; the agents it leaves out do not map (the declaration is not vacuous)."""
    b1d = np.array([np.cos(0.7), np.sin(0.7), 0.0])
    G, x_d = goal_frame(b1d), np.zeros(3)
    x, v, W = np.array([0.15, -0.08, 0.1]), np.array([0.2, -0.1, 0.05]), np.array([0.3, -0.4, 0.5])
    R = Rotation.from_euler("xyz", [0.1, -0.15, 1.1]).as_matrix()
    envs = [gym.make("QuadrotorMARL-v0", domain_randomization=False).unwrapped for _ in range(2)]
    starts = [(x, v, R, W), mirror_state(sym.S, x, v, R, W, G, x_d)]
    obs = [e.reset(seed=0, options={"state": dict(zip("xvRW", s)), "goal": {"x": x_d, "b1": b1d}})[0] for e, s in zip(envs, starts)]
    held = _agent_columns(envs[0], sym.agents)
    others = [a for a in envs[0].agents if a.name not in sym.agents]
    mismatch = {a.name: 0.0 for a in others}
    rng = np.random.default_rng(1)
    for step in range(120):
        for sl, _ in held.values():
            np.testing.assert_allclose(sym.apply_obs(obs[0])[sl], obs[1][sl], atol=1e-5, err_msg=f"step {step}")
        for a in others:
            mismatch[a.name] = max(mismatch[a.name], float(np.abs(sym.apply_obs(obs[0])[a.obs_slice] - obs[1][a.obs_slice]).max()))
        action = envs[0].nominal_action + rng.uniform(-0.02, 0.02, 5)
        out = [envs[0].step(action.astype(np.float32)), envs[1].step(sym.apply_action(action).astype(np.float32))]
        obs = [o[0] for o in out]
        rewards = [o[4]["agent_rewards"] for o in out]
        for k, a in enumerate(envs[0].agents):
            if a.name in sym.agents:
                assert rewards[0][k] == pytest.approx(rewards[1][k], abs=1e-7)
        assert out[0][2] == out[1][2]
        if out[0][2]:
            break
    assert step >= 60, "the flight crashed before the check meant anything"
    assert all(m > 1e-2 for m in mismatch.values()), mismatch


def test_the_translation_agent_has_three_mirrors_and_the_yaw_agent_the_one_that_keeps_the_heading():
    by_name = {s.name: s.agents for s in SYMMETRIES}
    assert by_name == {"y": ("translation", "yaw"), "x": ("translation",), "xy": ("translation",)}
    assert gym.make("QuadrotorSARL-v0").unwrapped.symmetries == ()
    for s in SYMMETRIES:  # each mirror is an involution
        o = np.arange(21.0) + 1
        np.testing.assert_array_equal(s.apply_obs(s.apply_obs(o)), o)
        np.testing.assert_array_equal(s.apply_action(s.apply_action(np.arange(5.0))), np.arange(5.0))


def test_symmetry_term_vanishes_for_an_equivariant_actor_which_holds_no_bias_at_the_goal():
    th.manual_seed(0)
    net = th.nn.Sequential(th.nn.Linear(21, 32), th.nn.Tanh(), th.nn.Linear(32, 5), th.nn.Tanh())
    g = MirrorMap(next(s for s in SYMMETRIES if s.name == "y"))

    def symmetrized(o):  # (f(o) + rho(g) f(g o)) / 2: g and rho(g) are involutions
        return 0.5 * (net(o) + g.action(net(g.obs(o))))

    obs = th.rand(256, 21) * 2 - 1
    with th.no_grad():
        assert distance(net(g.obs(obs)), g.action(net(obs))).item() > 1e-4
        assert distance(symmetrized(g.obs(obs)), g.action(symmetrized(obs))).item() < 1e-12
        env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
        at_goal = th.as_tensor(env.reset(seed=0, options={"state": {}})[0])[None]  # at rest on the goal: its own mirror image
        assert th.equal(g.obs(at_goal), at_goal)
        a = symmetrized(at_goal)[0]
        assert a[[1, 3, 4]].abs().max().item() < 1e-7  # tau_1, tau_3 and M3 vanish
        assert net(at_goal)[0, [1, 3, 4]].abs().max().item() > 1e-3


def test_lambda_sym_drives_the_actor_toward_equivariance_and_is_logged():
    env = gym.make("QuadrotorMARL-v0")
    obs = th.as_tensor(np.stack([env.reset(seed=k)[0] for k in range(256)]))
    maps = [MirrorMap(s) for s in SYMMETRIES]

    def asymmetry(model):
        with th.no_grad():
            a = model.actor(obs)
            return sum(distance(model.actor(m.obs(obs))[:, :4], m.action(a)[:, :4]).item() for m in maps)

    model = MATD3("MlpPolicy", env, lambda_sym=[300.0, 30.0], **SMALL)
    model.learn(200)
    before = asymmetry(model)
    model.train(gradient_steps=300, batch_size=64)
    assert asymmetry(model) < 0.2 * before
    assert {"train/translation/symmetry", "train/yaw/symmetry"} <= set(model.logger.name_to_value)
    plain = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), **SMALL)
    plain.learn(200)
    plain.train(gradient_steps=50, batch_size=64)
    assert not any("symmetry" in k for k in plain.logger.name_to_value)


def test_symmetries_survive_save_and_load(tmp_path):
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), lambda_sym=[1.0, 0.1], **SMALL)
    model.save(tmp_path / "m.zip")
    loaded = MATD3.load(tmp_path / "m.zip")
    assert [s.name for s in loaded.symmetries] == ["y", "x", "xy"]
    assert [g.mirrors for g in loaded._caps_groups()] == [(0, 1, 2), (0,)]
    loaded.set_env(gym.make("QuadrotorMARL-v0"))
    loaded.learn(250)  # trains with the restored mirrors


def test_lambda_sym_without_a_mirror_or_below_zero_is_refused():
    with pytest.raises(ValueError, match="no mirror symmetry"):
        CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), lambda_sym=0.5)
    with pytest.raises(ValueError, match="lambda_sym"):
        MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), lambda_sym=[-1.0, 0.0])
    with pytest.raises(ValueError, match="no mirror symmetry"):
        MATD3("MlpPolicy", gym.make("Pendulum-v1"), lambda_sym=1.0)


def test_observations_that_are_not_the_envs_own_have_no_mirror():
    """Frame stacking and VecNormalize change what the model sees: the env's maps do not apply,
    a default model still builds, and the symmetry options are refused by name."""
    stacked = lambda: VecFrameStack(make_vec_env("QuadrotorMARL-v0", 1), 2)  # noqa: E731
    normalized = lambda: VecNormalize(make_vec_env("QuadrotorMARL-v0", 1))  # noqa: E731
    for make in (stacked, normalized):
        assert MATD3("MlpPolicy", make(), policy_kwargs=dict(critic_net_arch=[32, 32])).symmetries == ()
        with pytest.raises(ValueError, match="lambda_sym > 0 for agent translation.*frame stacking or observation normalization"):
            MATD3("MlpPolicy", make(), lambda_sym=[1.0, 0.0], policy_kwargs=dict(critic_net_arch=[32, 32]))
        with pytest.raises(ValueError, match="mirror_batch > 0.*frame stacking or observation normalization"):
            MATD3("MlpPolicy", make(), mirror_batch=0.5, policy_kwargs=dict(critic_net_arch=[32, 32]))
    assert len(MATD3("MlpPolicy", VecNormalize(make_vec_env("QuadrotorMARL-v0", 1), norm_obs=False),
                     policy_kwargs=dict(critic_net_arch=[32, 32])).symmetries) == 3  # rewards only: the maps hold


def test_mirror_batch_replaces_that_fraction_of_the_batch_by_its_mirror_image():
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mirror_batch=1.0, **SMALL)
    model.learn(200)
    th.manual_seed(3)
    batch = model.replay_buffer.sample(512)
    y = MirrorMap(next(s for s in SYMMETRIES if s.name == "y"))
    out = model._prepare_batch(batch)  # every sample mirrored, by the one mirror that holds for both agents
    for name, kind in (("observations", "obs"), ("next_observations", "obs"), ("actions", "action")):
        assert th.equal(getattr(out, name), getattr(y, kind)(getattr(batch, name)))
    assert th.equal(out.agent_rewards, batch.agent_rewards) and th.equal(out.dones, batch.dones)
    model.mirror_batch = 0.5
    half = model._prepare_batch(batch)
    flipped = ~(half.observations == batch.observations).all(dim=1)
    assert 0.4 < flipped.float().mean().item() < 0.6
    assert th.equal(half.actions[flipped], y.action(batch.actions[flipped]))
    model.mirror_batch = 0.0
    assert model._prepare_batch(batch) is batch


@pytest.mark.slow  # trains two models' critics
def test_mirror_batch_teaches_the_critic_the_symmetry():
    """Critics fit to the same replay data, with and without mirrored samples: the one that saw
    them values a transition and its mirror image alike, several times more closely."""
    y = MirrorMap(next(s for s in SYMMETRIES if s.name == "y"))
    gaps = {}
    for fraction in (0.0, 0.5):
        model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mirror_batch=fraction, policy_delay=10**6, **SMALL)
        model.learn(800)  # random actions for 200 steps, then 600 critic updates
        th.manual_seed(0)
        batch = model.replay_buffer.sample(1024)
        with th.no_grad():
            q = model.critic(batch.observations, batch.actions)
            q_mirror = model.critic(y.obs(batch.observations), y.action(batch.actions))
        gaps[fraction] = (q - q_mirror).abs().mean().item() / q.abs().mean().item()
    assert gaps[0.5] < 0.5 * gaps[0.0], gaps


def test_mirror_batch_needs_a_mirror_that_holds_for_every_agent():
    with pytest.raises(ValueError, match="mirror_batch > 0"):
        CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), mirror_batch=0.5)
    with pytest.raises(ValueError, match=r"mirror_batch must be a fraction in \[0, 1\]"):
        MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mirror_batch=1.5)
