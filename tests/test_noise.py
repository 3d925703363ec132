"""noise_correlation and noise_scale: exploration noise with an AR(1) memory and its own size per agent."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

from sb3_quadmarl import CAPSTD3, MATD3, validation
from sb3_quadmarl.common.noise import CorrelatedNormalActionNoise

SMALL = dict(learning_starts=50, batch_size=16, seed=0, lambda_t=0.0, lambda_s=0.0, lambda_m=0.0, policy_kwargs=dict(critic_net_arch=[32, 32]))


def _draws(noise, n: int, seed: int = 3) -> np.ndarray:
    np.random.seed(seed)
    return np.stack([noise() for _ in range(n)])


def test_zero_correlation_draws_what_normal_noise_draws():
    mu, sigma = np.zeros(4), np.array([0.3, 0.3, 0.1, 0.2])
    white = _draws(NormalActionNoise(mu, sigma), 500)
    assert np.array_equal(_draws(CorrelatedNormalActionNoise(mu, sigma, 0.0), 500), white)


def test_each_dimension_keeps_sigma_and_correlates_as_rho():
    rho = np.array([0.0, 0.5, 0.975])
    noise = CorrelatedNormalActionNoise(np.zeros(3), np.full(3, 0.3), rho, dtype=np.float64)
    x = _draws(noise, 200_000)
    np.testing.assert_allclose(x.std(axis=0), 0.3, rtol=0.03)
    lag1 = [np.corrcoef(x[:-1, k], x[1:, k])[0, 1] for k in range(3)]
    np.testing.assert_allclose(lag1, rho, atol=0.01)
    lag40 = np.corrcoef(x[:-40, 2], x[40:, 2])[0, 1]
    assert lag40 == pytest.approx(0.975**40, abs=0.05)  # ~0.36: 0.2 s at 200 Hz


def test_reset_forgets_the_memory_and_a_decayed_sigma_applies_at_once():
    noise = CorrelatedNormalActionNoise(np.zeros(1), np.ones(1), 0.99, dtype=np.float64)
    np.random.seed(0)
    first = noise()
    noise.reset()
    np.random.seed(0)
    assert noise() == first  # the stationary draw again, not rho z + ...
    z = noise._z.copy()
    noise._sigma = np.array([0.5])
    np.random.seed(1)
    xi = np.random.standard_normal(1)
    np.random.seed(1)
    np.testing.assert_allclose(noise(), 0.5 * (0.99 * z + np.sqrt(1 - 0.99**2) * xi))


def test_matd3_correlates_the_yaw_agents_dimension_only_and_save_load_keeps_it(tmp_path):
    env = gym.make("QuadrotorMARL-v0")
    n = env.action_space.shape[0]
    base = NormalActionNoise(np.zeros(n), np.full(n, 0.3))
    model = MATD3("MlpPolicy", env, action_noise=base, noise_correlation=[0.0, 0.975], final_action_noise=0.05, **SMALL)
    noise = model.action_noise
    yaw = model.policy.action_slices[1]
    expected = np.zeros(n)
    expected[slice(*yaw)] = 0.975
    assert isinstance(noise, CorrelatedNormalActionNoise) and np.array_equal(noise.correlation, expected)
    model.learn(120)  # the schedule's sigma decay writes _sigma of the correlated noise
    assert float(np.mean(noise._sigma)) < 0.3
    model.save(tmp_path / "m")
    loaded = MATD3.load(tmp_path / "m", env=env)
    assert isinstance(loaded.action_noise, CorrelatedNormalActionNoise)
    assert np.array_equal(loaded.action_noise.correlation, expected)
    assert loaded.noise_correlation == [0.0, 0.975]


def test_zero_correlation_trains_the_same_run_as_white_noise():
    """noise_correlation 0 keeps the plain NormalActionNoise: the same weights after learning."""
    env = gym.make("QuadrotorSARL-v0")
    runs = []
    for kwargs in ({}, {"noise_correlation": 0.0}):
        noise = NormalActionNoise(np.zeros(4), np.full(4, 0.3))
        model = CAPSTD3("MlpPolicy", env, action_noise=noise, **{**SMALL, "policy_kwargs": dict(net_arch=[16, 16])}, **kwargs)
        assert type(model.action_noise) is NormalActionNoise
        model.learn(100)
        runs.append(model.policy.state_dict())
    assert all(np.array_equal(runs[0][k].numpy(), runs[1][k].numpy()) for k in runs[0])


def test_correlated_exploration_changes_the_run():
    env = gym.make("QuadrotorSARL-v0")
    actions = []
    for rho in (0.0, 0.9):
        noise = NormalActionNoise(np.zeros(4), np.full(4, 0.3))
        model = CAPSTD3("MlpPolicy", env, action_noise=noise, noise_correlation=rho, **{**SMALL, "policy_kwargs": dict(net_arch=[16, 16])})
        model.learn(100)
        actions.append(model.replay_buffer.actions[50:100].copy())
    assert not np.array_equal(actions[0], actions[1])


@pytest.mark.parametrize("bad", [1.0, -0.1, float("nan"), [0.5], [0.0, 0.5, 0.5], True])
def test_bad_correlations_are_refused_by_name(bad):
    env = gym.make("QuadrotorMARL-v0")
    noise = NormalActionNoise(np.zeros(4), np.full(4, 0.3))
    with pytest.raises(ValueError, match="noise_correlation must be a number in \\[0, 1\\) or one per agent \\(2\\)"):
        MATD3("MlpPolicy", env, action_noise=noise, noise_correlation=bad, **SMALL)
    if not isinstance(bad, list):  # validation cannot know the number of agents
        with pytest.raises(ValueError, match="hyperparameter noise_correlation"):
            validation.check("hyperparameter", "noise_correlation", bad)
    validation.check("hyperparameter", "noise_correlation", [0.0, 0.975])


def test_correlation_without_gaussian_noise_is_refused():
    env = gym.make("QuadrotorMARL-v0")
    with pytest.raises(ValueError, match="noise_correlation > 0 or noise_scale != 1 needs exploration noise"):
        MATD3("MlpPolicy", env, noise_correlation=0.9, **SMALL)
    ou = OrnsteinUhlenbeckActionNoise(np.zeros(4), np.full(4, 0.3))
    with pytest.raises(ValueError, match="noise_correlation and noise_scale need a NormalActionNoise"):
        MATD3("MlpPolicy", env, action_noise=ou, noise_correlation=0.9, **SMALL)


def test_noise_scale_shrinks_one_agents_noise_after_the_schedule():
    env = gym.make("QuadrotorMARL-v0")
    n = env.action_space.shape[0]
    base = NormalActionNoise(np.zeros(n), np.full(n, 0.3))
    model = MATD3("MlpPolicy", env, action_noise=base, noise_scale=[1.0, 0.25], final_action_noise=0.05, noise_decay_steps=1000, **SMALL)
    noise, yaw = model.action_noise, slice(*model.policy.action_slices[1])
    assert isinstance(noise, CorrelatedNormalActionNoise) and not np.any(noise.correlation)
    model.learn(500)  # sigma 0.3 -> 0.175 on every dimension; the factor after it
    sigma = noise._sigma
    np.testing.assert_allclose(sigma, 0.175, atol=0.002)
    x = _draws(noise, 50_000)
    expected = np.full(n, 1.0)
    expected[yaw] = 0.25
    np.testing.assert_allclose(x.std(axis=0), expected * sigma, rtol=0.03)
    with pytest.raises(ValueError, match="noise_scale must be a number >= 0 or one per agent \\(2\\)"):
        MATD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(n), np.full(n, 0.3)), noise_scale=[1.0, -0.5], **SMALL)
    with pytest.raises(ValueError, match="hyperparameter noise_scale"):
        validation.check("hyperparameter", "noise_scale", -0.5)


@pytest.mark.parametrize("kwargs, message", [
    ({"correlation": 1.0}, r"noise correlation must lie in \[0, 1\)"),
    ({"correlation": float("nan")}, r"noise correlation must lie in \[0, 1\)"),
    ({"correlation": [0.1, 0.2, 0.3]}, r"does not fit the action shape \(2,\)"),
    ({"correlation": 0.5, "scale": -1.0}, r"noise scale must be a finite number >= 0"),
    ({"correlation": 0.5, "scale": [1.0, 1.0, 1.0]}, r"noise scale .* does not fit the action shape \(2,\)"),
])
def test_the_noise_itself_refuses_bad_settings_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CorrelatedNormalActionNoise(np.zeros(2), np.ones(2), **kwargs)
