"""Mixed precision at the quadrotor's own value scale: near the goal the critics sit at Q ~ 60-100
and the actor needs differences of a few hundredths (docs/benchmarks.md, "Mixed precision")."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch as th

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import CAPSTD3, MATD3

Q_NEAR_GOAL = 90.0


def _model(kind: str, mixed_precision: bool, width: int = 256):
    if kind == "sarl":
        env = gym.make("QuadrotorSARL-v0")
        return CAPSTD3("MlpPolicy", env, mixed_precision=mixed_precision, seed=0, policy_kwargs=dict(net_arch=dict(pi=[16, 16], qf=[width, width])))
    env = gym.make("QuadrotorMARL-v0")
    batched = kind != "ctde_unbatched"
    return MATD3("MlpPolicy", env, mixed_precision=mixed_precision, seed=0, policy_kwargs=dict(critic_net_arch=[width, width], batched_critics=batched))


def _q1(model, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    q = model.critic(obs, actions)
    return (q[0][0] if isinstance(q, th.Tensor) else q[0])[:, 0].float()  # MATD3: (agents, critics, B, 1)


def _lift_to(model, value: float) -> None:
    """Shift every Q-head's output bias so the values sit near ``value``, as a trained critic's do."""
    critic = model.critic
    if getattr(critic, "batched", False):
        output_biases = [critic.biases[-1]]
    else:
        heads = critic.heads if hasattr(critic, "heads") else critic.q_networks
        output_biases = [[m for m in head if isinstance(m, th.nn.Linear)][-1].bias for head in heads]
    with th.no_grad():
        for bias in output_biases:
            bias.add_(value)


@pytest.mark.parametrize("kind", ["ctde", "ctde_unbatched", "sarl"])
def test_the_critic_resolves_a_thrust_sweep_near_the_goal_under_autocast(kind):
    model = _model(kind, mixed_precision=True)
    _lift_to(model, Q_NEAR_GOAL)
    env = model.get_env()
    obs = th.as_tensor(env.reset()).repeat(201, 1)
    actions = th.zeros(201, model.action_space.shape[0])
    actions[:, 1] = th.linspace(-1, 1, 201)  # tau_1 (MARL) / motor 2 (SARL) over its whole range
    with th.no_grad():
        with model._autocast():
            mixed = _q1(model, obs, actions)
        exact = _q1(model, obs, actions)
    assert abs(float(exact.mean()) - Q_NEAR_GOAL) < 1.0
    assert len(th.unique(mixed)) >= 100, f"{len(th.unique(mixed))} distinct Q values over the sweep"  # bf16 output: 1
    assert float((mixed - exact).abs().max()) < 0.01


def _fit_slope(mixed_precision: bool, slope: float, steps: int = 300) -> float:
    """Fit the CTDE critic to Q = 90 + slope * a_f (the thrust action) on random observations with
    the model's own training step (autocast context, loss, clipping, AdamW), then read the fitted
    slope off the network by a finite difference across a_f = -0.5 .. 0.5."""
    th.manual_seed(0)
    model = _model("ctde", mixed_precision, width=128)
    _lift_to(model, Q_NEAR_GOAL)
    for g in model.critic.optimizer.param_groups:
        g["lr"] = 1e-3
    low, high = -0.3, 0.3
    n_obs, n_act = model.observation_space.shape[0], model.action_space.shape[0]
    for _ in range(steps):
        obs = th.empty(256, n_obs).uniform_(low, high)
        actions = th.empty(256, n_act).uniform_(-1, 1)
        target = Q_NEAR_GOAL + slope * actions[:, :1]
        with model._autocast():
            q = model.critic(obs, actions)
            loss = sum(th.nn.functional.mse_loss(q[i, k].float(), target) for i in range(q.shape[0]) for k in range(q.shape[1]))
        model._optimize(model.critic, loss.float())
    obs = th.empty(512, n_obs).uniform_(low, high)
    lo, hi = th.zeros(512, n_act), th.zeros(512, n_act)
    lo[:, 0], hi[:, 0] = -0.5, 0.5
    with th.no_grad():
        return float((_q1(model, obs, hi) - _q1(model, obs, lo)).mean())


def test_mixed_precision_fits_a_near_goal_slope_as_well_as_fp32():
    slope = 0.03  # |dQ/da| near the goal (docs/results.md)
    fp32 = _fit_slope(False, slope)
    mixed = _fit_slope(True, slope)
    assert abs(fp32 - slope) < 0.3 * slope, fp32  # the fit itself works
    assert abs(mixed - slope) < max(1.5 * abs(fp32 - slope), 0.1 * slope), (mixed, fp32)


# ---- q_offset: the critics fit Q - q_offset ------------------------------------------------------


def _fit_rmse(q_offset: float, steps: int = 3000, dim: int = 8, width: int = 64, batch: int = 128) -> float:
    """rms error of a 64-wide ReLU net (AdamW defaults, lr 3e-4) fitted from fresh batches to a value
    function at the near-goal scale, Q = 92 + O(1) structure + a 0.03 action slope (the last column
    the action), measured on 4096 fresh points."""
    from torch import nn

    from sb3_quadmarl.common.precision import with_fp32_output

    features = th.randn(dim, 8, generator=th.Generator().manual_seed(0))

    def value(x: th.Tensor) -> th.Tensor:
        return 92.0 + 0.5 * th.tanh(x @ features).sum(1, keepdim=True) - 0.03 * x[:, -1:] * (1 + x[:, :1])

    th.manual_seed(0)
    net = with_fp32_output(nn.Sequential(nn.Linear(dim, width), nn.ReLU(), nn.Linear(width, width), nn.ReLU(), nn.Linear(width, 1)), q_offset)
    optimizer = th.optim.AdamW(net.parameters(), lr=3e-4, weight_decay=0.01)
    for _ in range(steps):
        x = th.rand(batch, dim) * 2 - 1
        loss = (net(x) - value(x)).pow(2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    x = th.rand(4096, dim) * 2 - 1
    with th.no_grad():
        return (net(x) - value(x)).pow(2).mean().sqrt().item()


def test_an_offset_near_the_value_lets_the_same_critic_fit_it_far_more_closely():
    """Carried in the weights, Q ~ 92 takes thousands of AdamW steps to reach, and the structure
    on top of it is fitted late; as an offset it costs nothing and the net fits the structure."""
    with_offset, without = _fit_rmse(90.0), _fit_rmse(0.0)
    assert with_offset < 0.2
    assert without > 10 * with_offset


@pytest.mark.parametrize("kind", ["ctde", "ctde_unbatched", "sarl"])
def test_q_offset_shifts_every_head_and_target_by_exactly_the_offset_and_survives_save_load(kind, tmp_path):
    env = gym.make("QuadrotorSARL-v0" if kind == "sarl" else "QuadrotorMARL-v0")
    models = []
    for offset in (0.0, 90.0):
        if kind == "sarl":
            models.append(CAPSTD3("MlpPolicy", env, seed=0, policy_kwargs=dict(net_arch=[32, 32], q_offset=offset)))
        else:
            models.append(MATD3("MlpPolicy", env, seed=0, policy_kwargs=dict(critic_net_arch=[32, 32], batched_critics=kind == "ctde", q_offset=offset)))
    obs, act = th.rand(6, env.observation_space.shape[0]) * 2 - 1, th.rand(6, env.action_space.shape[0]) * 2 - 1
    with th.no_grad():
        for net in ("critic", "critic_target"):
            plain, shifted = (th.stack(list(getattr(m, net)(obs, act))) for m in models)
            th.testing.assert_close(shifted - plain, th.full_like(plain, 90.0))
    models[1].save(tmp_path / "m")
    loaded = type(models[1]).load(tmp_path / "m")
    assert loaded.policy.q_offset == 90.0
    with th.no_grad():
        th.testing.assert_close(th.stack(list(loaded.critic(obs, act))), th.stack(list(models[1].critic(obs, act))))


@pytest.mark.parametrize("batched", [True, False])
def test_a_per_agent_q_offset_shifts_each_agents_heads_by_its_own_offset_and_survives_save_load(batched, tmp_path):
    """For agents with their own discount (``agent_gamma``) the values sit at their own scale."""
    env = gym.make("QuadrotorMARL-v0")
    models = [MATD3("MlpPolicy", env, seed=0, policy_kwargs=dict(critic_net_arch=[32, 32], batched_critics=batched, q_offset=offset))
              for offset in (0.0, [90.0, 45.0])]
    obs, act = th.rand(6, env.observation_space.shape[0]) * 2 - 1, th.rand(6, env.action_space.shape[0]) * 2 - 1
    with th.no_grad():
        plain, shifted = (m.critic(obs, act) for m in models)  # (agents, heads, B, 1)
        th.testing.assert_close(shifted[0] - plain[0], th.full_like(plain[0], 90.0))
        th.testing.assert_close(shifted[1] - plain[1], th.full_like(plain[1], 45.0))
        th.testing.assert_close(models[1].critic.agent_q1(obs, th.stack([act, act]))[1] - models[0].critic.agent_q1(obs, th.stack([act, act]))[1],
                                th.full((6, 1), 45.0))
    models[1].save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m")
    assert loaded.policy.q_offset == [90.0, 45.0]
    with th.no_grad():
        th.testing.assert_close(loaded.critic(obs, act), models[1].critic(obs, act))


def test_a_bad_q_offset_is_refused_by_name():
    for bad in (float("nan"), "90", True, [90.0, float("inf")]):
        with pytest.raises(ValueError, match="q_offset must be a finite number"):
            MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), policy_kwargs=dict(q_offset=bad))
    with pytest.raises(ValueError, match=r"q_offset must be one number or one per agent \(2\)"):
        MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), policy_kwargs=dict(q_offset=[90.0, 45.0, 1.0]))
