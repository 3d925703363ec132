"""The update's faster paths compute what the plain ones do: per-agent clipping as torch's
``clip_grad_norm_`` on each agent, the soft target update as SB3's ``polyak_update``, and the
regularizers' one stacked actor pass as one pass per input."""

from __future__ import annotations

import copy

import gymnasium as gym
import pytest
import torch as th
from stable_baselines3.common.utils import polyak_update

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.optim import clip_grad_norms
from sb3_quadmarl.common.regularizers import caps_penalty, distance, perturb


def test_clip_grad_norms_is_clip_grad_norm_on_each_group_bit_for_bit():
    th.manual_seed(0)
    big = [th.randn(4, 30, 128) * 3, th.randn(4, 1, 128)]  # norm far above 1: scaled
    small = [th.randn(16, 16) * 1e-3, th.randn(16) * 1e-3]  # norm below 1: left alone
    params = [th.nn.Parameter(th.zeros_like(g)) for g in big + small]
    for p, g in zip(params, big + small):
        p.grad = g.clone()
    th.nn.utils.clip_grad_norm_(params[:2], 1.0)
    th.nn.utils.clip_grad_norm_(params[2:], 1.0)
    ours = [g.clone() for g in big + small]
    clip_grad_norms([ours[:2], ours[2:]], 1.0)
    assert all(th.equal(a, p.grad) for a, p in zip(ours, params))
    assert th.equal(ours[2], small[0]) and not th.equal(ours[0], big[0])


def test_the_soft_target_update_is_polyak_update_bit_for_bit():
    model = CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), policy_kwargs=dict(net_arch=[16, 16]), seed=0, tau=0.02)
    with th.no_grad():  # online and target apart, as after some updates
        for p in [*model.critic.parameters(), *model.actor.parameters()]:
            p.add_(th.randn_like(p))
    critic_target, actor_target = copy.deepcopy(model.critic_target), copy.deepcopy(model.actor_target)
    for _ in range(5):
        model._update_targets()
        polyak_update(model.critic.parameters(), critic_target.parameters(), model.tau)
        polyak_update(model.actor.parameters(), actor_target.parameters(), model.tau)
    for ours, sb3 in [(model.critic_target, critic_target), (model.actor_target, actor_target)]:
        assert all(th.equal(a, b) for a, b in zip(ours.parameters(), sb3.parameters()))


@pytest.mark.parametrize("equivariant", [False, True])
def test_the_stacked_actor_pass_gives_each_terms_own_pass(equivariant):
    """L_T, L_S and L_sym from one actor call on the stacked inputs equal the terms computed from
    one call per input (the same perturbation drawn), and pi(s) is the actor's own output."""
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), lambda_sym=[1.0, 0.5], equivariant_actor=[False, equivariant],
                  policy_kwargs=dict(critic_net_arch=[32, 32]), seed=0)
    groups, maps = model._caps_groups(), model._mirror_maps
    obs, next_obs = th.randn(64, model.observation_space.shape[0]), th.randn(64, model.observation_space.shape[0])
    th.manual_seed(1)
    actions, penalties, logs = caps_penalty(model.actor, obs, next_obs, model._nominal_tensor, 0.05, groups, maps)
    th.manual_seed(1)
    perturbed = perturb(obs, 0.05)
    with th.no_grad():
        pi, pi_next, pi_perturbed = model.actor(obs), model.actor(next_obs), model.actor(perturbed)
        assert th.allclose(actions, pi, atol=1e-6)
        for g in groups:
            a = pi[:, g.actions]
            assert logs[f"train/{g.prefix}caps_temporal"] == pytest.approx(distance(a, pi_next[:, g.actions]).item(), rel=1e-5)
            assert logs[f"train/{g.prefix}caps_spatial"] == pytest.approx(distance(a, pi_perturbed[:, g.actions]).item(), rel=1e-5)
            sym = sum(distance(model.actor(maps[m].obs(obs))[:, g.actions], maps[m].action(pi)[:, g.actions]) for m in g.mirrors) / len(g.mirrors)
            assert logs[f"train/{g.prefix}symmetry"] == pytest.approx(sym.item(), rel=1e-5, abs=1e-9)
