"""Actors averaged over the group of their mirrors (``equivariant_actor``): exact equivariance,
no moment at the goal whatever the weights, training, save/load and export."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_quadmarl import MATD3
from sb3_quadmarl.common.equivariance import GroupAveragedNet, compose, group_closure, invert
from sb3_quadmarl.common.regularizers import MirrorMap
from sb3_quadmarl.export import main as export_main

SMALL = dict(learning_starts=100, batch_size=64, seed=0, policy_kwargs=dict(critic_net_arch=[32, 32]))
M3 = 4  # the yaw agent's action in the joint action


def _obs(n: int = 256) -> th.Tensor:
    env = gym.make("QuadrotorMARL-v0")
    return th.as_tensor(np.stack([env.reset(seed=k)[0] for k in range(n)]))


def _push_biases(model: MATD3, value: float = 0.3) -> None:
    """Give every layer of every actor a bias, so a plain actor commands a moment at the goal."""
    with th.no_grad():
        for p in model.actor.parameters():
            if p.ndim == 1:
                p.add_(value)


def test_the_mirrors_generate_the_square_for_translation_and_a_pair_for_yaw():
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=True, **SMALL)
    mirrors = model.policy.actor_mirrors
    assert [len(m) for m in mirrors] == [3, 1]  # x, y and the diagonal; the mirror through the heading
    for agent_mirrors, size in zip(mirrors, (8, 2)):
        group = group_closure(agent_mirrors)
        assert len(group) == size
        keys = {tuple(o[0]) + tuple(o[1]) + tuple(a[0]) + tuple(a[1]) for o, a in group}
        for o, a in group:  # closed under composition and inverse
            for o2, a2 in group:
                g = (compose(o, o2), compose(a, a2))
                assert tuple(g[0][0]) + tuple(g[0][1]) + tuple(g[1][0]) + tuple(g[1][1]) in keys
            inv = (invert(o), invert(a))
            assert tuple(inv[0][0]) + tuple(inv[0][1]) + tuple(inv[1][0]) + tuple(inv[1][1]) in keys


def test_the_group_average_is_equivariant_under_every_mirror_and_the_plain_actor_is_not():
    obs = _obs()
    models = {flag: MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=flag, **SMALL)
              for flag in (False, True)}
    for model in models.values():
        _push_biases(model)
    for s in models[True].symmetries:
        g = MirrorMap(s)
        with th.no_grad():
            gaps = {flag: (m.actor(g.obs(obs)) - g.action(m.actor(obs))).abs().max().item() for flag, m in models.items()}
        assert gaps[True] < 1e-6, s.name
        assert gaps[False] > 1e-3, s.name


def test_at_rest_on_the_goal_it_commands_no_moment_whatever_its_weights():
    env = gym.make("QuadrotorMARL-v0", domain_randomization=False)
    at_goal = th.as_tensor(env.reset(seed=0, options={"state": {}})[0])[None]
    for flags, moment_free in (([False, True], [M3]), ([True, True], [1, 3, M3])):  # tau_1, tau_3 (goal frame), M3
        model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=flags, **SMALL)
        plain = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), **SMALL)
        for m in (model, plain):
            _push_biases(m)
        with th.no_grad():
            assert model.actor(at_goal)[0, moment_free].abs().max().item() < 1e-7
            assert plain.actor(at_goal)[0, moment_free].abs().min().item() > 1e-3
    np.testing.assert_array_equal(model.actor.agents[1].net[0].weight.shape, (8, 6))  # the average wraps the paper's yaw MLP
    # the yaw flag alone leaves the translation actor as it is
    assert isinstance(MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[False, True], **SMALL).actor.agents[0], th.nn.Sequential)


def test_it_trains_through_the_average_stays_equivariant_and_survives_save_and_load(tmp_path):
    obs = _obs(64)
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[False, True], **SMALL)
    before = [p.detach().clone() for p in model.actor.agents[1].parameters()]
    model.learn(300)
    assert any(not th.equal(b, p) for b, p in zip(before, model.actor.agents[1].parameters()))  # the yaw MLP learned
    g = MirrorMap(next(s for s in model.symmetries if s.name == "y"))
    with th.no_grad():
        assert (model.actor(g.obs(obs))[:, M3] + model.actor(obs)[:, M3]).abs().max().item() < 1e-6
    model.save(tmp_path / "m.zip")
    loaded = MATD3.load(tmp_path / "m.zip", env=gym.make("QuadrotorMARL-v0"))
    assert loaded.equivariant_actor == [False, True] and loaded.actor.agents[1].group_size == 2
    np.testing.assert_array_equal(loaded.predict(obs.numpy(), deterministic=True)[0], model.predict(obs.numpy(), deterministic=True)[0])
    loaded.learn(50, reset_num_timesteps=False)  # goes on training with the restored average


def test_bad_settings_are_refused_by_name():
    with pytest.raises(ValueError, match="equivariant_actor must be true, false or one of them per agent"):
        MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[True], **SMALL)
    with pytest.raises(ValueError, match="equivariant_actor for agent agent, but the env declares no mirror"):
        MATD3("MlpPolicy", gym.make("Pendulum-v1"), equivariant_actor=True, **SMALL)
    net = th.nn.Linear(3, 1)
    with pytest.raises(ValueError, match="signed permutation"):
        GroupAveragedNet(net, [([0, 0, 2], [1.0, 1.0, 1.0], [0], [-1.0])])
    with pytest.raises(ValueError, match="at least one mirror"):
        GroupAveragedNet(net, [])


def test_the_export_flies_the_average(tmp_path):
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[False, True], **SMALL)
    _push_biases(model)
    model.save(tmp_path / "m.zip")
    out = tmp_path / "export"
    assert export_main([str(tmp_path / "m.zip"), "--env", "QuadrotorMARL-v0", "--format", "torchscript", "-o", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    translation, yaw = manifest["agents"]
    assert (translation["network"]["group_average"], yaw["network"]["group_average"]) == (1, 2)
    assert yaw["network"]["hidden"] == [8, 8]
    assert manifest["model_config"]["equivariant_actor"] == [False, True]
