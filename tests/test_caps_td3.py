"""CAPS-TD3 and the shared hook-based TD3 step."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common import SGDRSchedule, perturb

SMALL = dict(net_arch=[32, 32], optimizer_class=th.optim.Adam)
OFF = dict(lambda_t=0.0, lambda_s=0.0, lambda_m=0.0)


def _state(model):
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


def test_all_weights_zero_is_bit_identical_to_sb3_td3():
    kw = dict(learning_starts=100, seed=3, batch_size=64, policy_delay=2, action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)))
    stock = TD3("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(net_arch=[32, 32]), **kw).learn(700)
    ours = CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=SMALL, **OFF, **kw).learn(700)
    a, b = _state(stock), _state(ours)
    assert a.keys() == b.keys() and all(th.equal(a[k], b[k]) for k in a)
    sa, sb = stock.critic.optimizer.state_dict()["state"], ours.critic.optimizer.state_dict()["state"]
    assert all(th.equal(sa[i]["exp_avg"], sb[i]["exp_avg"]) for i in sa)


@pytest.fixture(scope="module")
def warm_model():
    model = CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), learning_starts=300, seed=0, policy_kwargs=SMALL, **OFF)
    model.learn(300)  # fills the buffer, no gradient step
    return model, model.replay_buffer.sample(64)


def _actor_grad(warm, **weights):
    model, batch = warm
    for name in ("lambda_t", "lambda_s", "lambda_m"):
        setattr(model, name, weights.get(name, 0.0))
    th.manual_seed(0)
    model.actor.optimizer.zero_grad()
    loss, logs = model._actor_loss(batch)
    loss.backward()
    return th.cat([p.grad.flatten() for p in model.actor.parameters()]), logs


@pytest.mark.parametrize("term, tag", [("lambda_t", "caps_temporal"), ("lambda_s", "caps_spatial"), ("lambda_m", "caps_magnitude")])
def test_each_term_changes_the_actor_gradient_only_when_weighted(warm_model, term, tag):
    base, base_logs = _actor_grad(warm_model)
    assert base_logs == {}
    again, _ = _actor_grad(warm_model)
    assert th.equal(base, again)
    weighted, logs = _actor_grad(warm_model, **{term: 0.5})
    assert not th.allclose(base, weighted)
    assert list(logs) == [f"train/{tag}"] and logs[f"train/{tag}"] > 0


def test_spatial_term_perturbs_the_observation(warm_model):
    model, batch = warm_model
    model.lambda_t, model.lambda_s, model.lambda_m = 0.0, 0.5, 0.0
    seen = []
    hook = model.actor.register_forward_pre_hook(lambda module, args: seen.append(args[0].detach().clone()))
    try:
        model._actor_loss(batch)
    finally:
        hook.remove()
    (stacked,) = seen  # one pass over s and s_bar
    plain, perturbed = stacked.split(len(batch.observations))
    assert th.equal(plain, batch.observations)
    assert (perturbed - plain).std().item() == pytest.approx(model.caps_sigma, rel=0.15)
    assert perturb(th.zeros(4096, 3), 0.05).std().item() == pytest.approx(0.05, rel=0.05)


def test_spatial_term_is_a_ridge_on_the_policys_gain():
    """For a linear policy a = K s + b, E[L_S] = sigma^2 |K|^2 / n_actions, whatever the state: it
    shrinks the gain, so errors well below sigma (in observation units) get no action
    (docs/results.md, "Toward precise flight")."""
    from sb3_quadmarl.common.regularizers import CAPSGroup, caps_penalty

    th.manual_seed(0)
    actor = th.nn.Linear(6, 2)
    with th.no_grad():
        actor.weight.copy_(th.tensor([[4.0, 0, 0, 1, 0, 0], [0, 0, -2, 0, 0, 0.5]]))
    obs = th.rand(200_000, 6)
    group = CAPSGroup("", slice(0, 2), lambda_t=0.0, lambda_s=1.0, lambda_m=0.0)
    for sigma in (0.05, 0.01):
        _, _, logs = caps_penalty(actor, obs, obs, th.zeros(2), sigma, [group])
        ridge = sigma**2 * actor.weight.pow(2).sum().item() / 2
        assert logs["train/caps_spatial"] == pytest.approx(ridge, rel=0.02)


def test_the_magnitude_target_is_the_hover_thrust_on_the_action_scale():
    env = gym.make("QuadrotorSARL-v0")
    default = CAPSTD3("MlpPolicy", env, seed=0)
    hover = env.unwrapped.params.hover_thrust
    np.testing.assert_allclose(default.nominal_action_scaled, env.unwrapped.physical_to_action(np.full(4, hover)), atol=1e-6)
    # paper T_bar = mg/4 on the affine [T_min, T_max] -> [-1, 1] scale, typed in: -0.14005
    assert default.nominal_action_scaled == pytest.approx(np.full(4, 2 * (2.15 * 9.81 / 4 - 0.5) / (2.2 * 2.15 * 9.81 / 4 - 0.5) - 1), abs=1e-6)
    assert np.array_equal(CAPSTD3("MlpPolicy", gym.make("Pendulum-v1"), seed=0).nominal_action_scaled, [0.0])  # no hover: the centre


def test_bad_configurations_are_refused():
    env = gym.make("Pendulum-v1")
    with pytest.raises(ValueError, match="next observation"):  # it replaces s_{t+1}, which L_T needs
        CAPSTD3("MlpPolicy", env, optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False})
    with pytest.raises(ValueError, match="lambda_s"):
        CAPSTD3("MlpPolicy", env, lambda_s=-1.0)
    with pytest.raises(ValueError, match="sgdr_kwargs"):
        CAPSTD3("MlpPolicy", env, sgdr_kwargs={"eta_max": 1.0})
    with pytest.raises(ValueError, match="NormalActionNoise"):
        CAPSTD3("MlpPolicy", env, final_action_noise=0.05)
    with pytest.raises(TypeError):
        CAPSTD3("MlpPolicy", env, lambda_typo=1.0)
    CAPSTD3("MlpPolicy", env, optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False}, lambda_t=0.0)  # fine without L_T


def test_sgdr_schedule_follows_torch_cosine_warm_restarts():
    s = SGDRSchedule(1e-4, 1e-6, t0_fraction=0.5)
    assert s(1.0) == pytest.approx(1e-4)
    assert s(0.75) == pytest.approx(1e-6 + (1e-4 - 1e-6) * 0.5, rel=1e-6)  # half-way through cycle 1
    assert s(0.5 + 1e-9) == pytest.approx(1e-6, rel=1e-3) and s(0.5) == pytest.approx(1e-4)  # restart
    assert s(0.0) == pytest.approx(1e-6, rel=1e-3)
    with pytest.raises(ValueError):
        SGDRSchedule(1e-6, 1e-4)


def test_gradient_clipping_bounds_the_global_norm(warm_model):
    model, batch = warm_model
    model.max_grad_norm = 1e-3
    try:
        loss, _ = model._actor_loss(batch)
        model._optimize(model.actor, 1e6 * loss)
        norm = th.linalg.vector_norm(th.cat([p.grad.flatten() for p in model.actor.parameters()]))
        assert norm.item() == pytest.approx(1e-3, rel=1e-4)
    finally:
        model.max_grad_norm = None


def test_recipe_drives_learning_rate_and_noise(tmp_path):
    model = CAPSTD3(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        learning_rate=1e-4,
        sgdr_kwargs={"eta_min": 1e-6},
        action_noise=NormalActionNoise(np.zeros(1), 0.3 * np.ones(1)),
        final_action_noise=0.05,
        max_grad_norm=100.0,
        learning_starts=50,
        seed=0,
    )
    model.learn(400)
    lr = model.actor.optimizer.param_groups[0]["lr"]
    assert lr < 2e-6  # annealed to eta_min by the end
    assert model.action_noise._sigma[0] == pytest.approx(0.05, abs=0.001)
    assert isinstance(model.learning_rate, SGDRSchedule)


def test_save_load_keeps_hyperparameters_and_predictions(tmp_path):
    env = gym.make("QuadrotorSARL-v0")
    model = CAPSTD3(
        "MlpPolicy", env, learning_starts=50, seed=1, lambda_t=0.2, lambda_s=0.1, lambda_m=0.3, caps_sigma=0.02,
        max_grad_norm=100.0, sgdr_kwargs={"eta_min": 1e-6}, action_noise=NormalActionNoise(np.zeros(4), 0.3 * np.ones(4)),
        final_action_noise=0.05,
    )
    model.learn(120)
    model.save(tmp_path / "caps")
    loaded = CAPSTD3.load(tmp_path / "caps", env=env)
    for name in ("lambda_t", "lambda_s", "lambda_m", "caps_sigma", "max_grad_norm", "final_action_noise", "policy_delay", "tau"):
        assert getattr(loaded, name) == getattr(model, name), name
    np.testing.assert_array_equal(loaded.nominal_action_scaled, model.nominal_action_scaled)
    np.testing.assert_array_equal(loaded.initial_action_noise, model.initial_action_noise)
    assert loaded.policy.actor.mu[0].out_features == 16 and isinstance(loaded.actor.optimizer, th.optim.AdamW)
    obs = np.stack([env.observation_space.sample() for _ in range(8)])
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    without_env = CAPSTD3.load(tmp_path / "caps")
    np.testing.assert_array_equal(without_env.nominal_action_scaled, model.nominal_action_scaled)
    loaded.learn(60, reset_num_timesteps=False)  # training continues after load


def test_runs_with_vec_env_callbacks_and_progress_bar(tmp_path):
    venv = make_vec_env("QuadrotorMARL-v0", n_envs=2, seed=0)
    model = CAPSTD3("MlpPolicy", venv, learning_starts=40, seed=0, train_freq=2)
    model.learn(200, callback=CheckpointCallback(save_freq=50, save_path=str(tmp_path)), progress_bar=True)
    assert sorted(p.name for p in tmp_path.iterdir())  # checkpoints written
    assert model.predict(venv.reset())[0].shape == (2, 5)


def test_quadrotor_run_logs_every_term_to_tensorboard(tmp_path):
    model = CAPSTD3(
        "MlpPolicy", gym.make("QuadrotorSARL-v0"), learning_starts=100, seed=0, tensorboard_log=str(tmp_path),
        action_noise=NormalActionNoise(np.zeros(4), 0.3 * np.ones(4)), final_action_noise=0.05, sgdr_kwargs={"eta_min": 1e-6},
    )
    model.learn(600, log_interval=1)
    (run,) = list(tmp_path.iterdir())
    assert run.name == "CAPSTD3_1"
    acc = EventAccumulator(str(run))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    expected = {"train/actor_loss", "train/critic_loss", "train/caps_temporal", "train/caps_spatial", "train/caps_magnitude", "train/learning_rate", "train/noise_scale", "time/fps"}
    assert expected <= tags, expected - tags
    assert all(np.isfinite(e.value) for tag in expected for e in acc.Scalars(tag))
    noise = [e.value for e in acc.Scalars("train/noise_scale")]
    assert noise[-1] < noise[0]


@pytest.mark.slow
def test_learns_pendulum_quickly():
    model = CAPSTD3(
        "MlpPolicy", gym.make("Pendulum-v1"), learning_rate=1e-3, gamma=0.98, learning_starts=1000, seed=0,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        lambda_t=0.1, lambda_s=0.1, lambda_m=0.01, policy_kwargs=dict(net_arch=[64, 64]),
    )
    model.learn(8000)
    mean_return, _ = evaluate_policy(model, Monitor(gym.make("Pendulum-v1")), n_eval_episodes=10)
    assert mean_return > -500  # random actions score about -1200


@pytest.mark.slow
def test_fused_adamw_is_the_default_and_mixed_precision_learns_as_well():
    model = CAPSTD3(
        "MlpPolicy", gym.make("Pendulum-v1"), learning_rate=1e-3, gamma=0.98, learning_starts=1000, seed=0, mixed_precision=True,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        lambda_t=0.1, lambda_s=0.1, lambda_m=0.01, policy_kwargs=dict(net_arch=[64, 64]),
    )
    assert model.actor.optimizer.defaults.get("fused") is True and isinstance(model.actor.optimizer, th.optim.AdamW)
    model.learn(8000)
    assert all(p.dtype == th.float32 for p in model.policy.parameters())  # fp32 master weights
    mean_return, _ = evaluate_policy(model, Monitor(gym.make("Pendulum-v1")), n_eval_episodes=10)
    assert mean_return > -500  # as the fp32 run in test_learns_pendulum_quickly


@pytest.mark.parametrize("algo, task, env_id", [(CAPSTD3, "sarl", "QuadrotorSARL-v0"), (MATD3, "marl", "QuadrotorMARL-v0")])
def test_nominal_action_is_the_same_on_the_batched_vec_env(algo, task, env_id):
    from sb3_quadmarl.envs import QuadrotorVecEnv

    on_gym = algo("MlpPolicy", gym.make(env_id), seed=0).nominal_action_scaled
    on_vec = algo("MlpPolicy", QuadrotorVecEnv(task, 2), seed=0).nominal_action_scaled
    np.testing.assert_allclose(on_vec, on_gym)
    assert on_vec[0] < -0.1  # hover thrust, not the centre of the action box


def test_protocol_callback_evaluates_with_the_training_env_configuration(tmp_path):
    from sb3_quadmarl.callbacks import ProtocolEvalCallback

    env = gym.make("QuadrotorSARL-v0", alpha=1.0, k_x_abs=3.0)
    model = CAPSTD3("MlpPolicy", env, learning_starts=20, seed=0, tensorboard_log=str(tmp_path))
    callback = ProtocolEvalCallback(eval_freq=30, n_starts=2, duration_s=0.1)
    model.learn(40, callback=callback)
    assert callback._env_kwargs["alpha"] == 1.0 and callback._env_kwargs["k_x_abs"] == 3.0  # the training env's, not the defaults
    acc = EventAccumulator(str(next(tmp_path.iterdir())))
    acc.Reload()
    assert {"eval/ex_cm_30deg", "eval/eb1_deg_150deg"} <= set(acc.Tags()["scalars"])
