"""ActorAveragingCallback: the final actor is the exponential average of the late actors."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from sb3_quadmarl import CAPSTD3
from sb3_quadmarl.callbacks import RAW_FINAL_MODEL, ActorAveragingCallback


def _flat(actor) -> np.ndarray:
    return th.cat([p.detach().flatten() for p in actor.parameters()]).double().numpy()


class RecordActor(BaseCallback):
    """The actor's flattened weights at every step (the averaging callback only reads them, so
    the order in a CallbackList does not change them), and at the end of training (before the
    swap when this callback comes first in the list, after it otherwise)."""

    def __init__(self) -> None:
        super().__init__()
        self.steps: list[int] = []
        self.weights: list[np.ndarray] = []

    def _on_step(self) -> bool:
        self.steps.append(self.model.num_timesteps)
        self.weights.append(_flat(self.model.actor))
        return True

    def _on_training_end(self) -> None:
        self.at_end = _flat(self.model.actor)


def _pendulum(**kwargs) -> CAPSTD3:
    return CAPSTD3("MlpPolicy", "Pendulum-v1", learning_starts=50, lambda_t=0.0, lambda_s=0.0, lambda_m=0.0, seed=0,
                   policy_kwargs=dict(net_arch=[16, 16], optimizer_class=th.optim.Adam), **kwargs)


def test_the_final_actor_is_the_exponential_average_since_the_start_step(tmp_path):
    model = _pendulum(learning_rate=3e-3)
    record, averaging = RecordActor(), ActorAveragingCallback(halflife_steps=40, start_fraction=0.5, raw_model_save_path=str(tmp_path))
    model.learn(300, callback=CallbackList([record, averaging]))  # record's end: the raw actor, before the swap
    assert averaging.start_step == 150
    tau = 1.0 - 0.5 ** (1 / 40)
    expected = None
    for step, w in zip(record.steps, record.weights):
        if step >= 150:
            expected = w.copy() if expected is None else (1 - tau) * expected + tau * w
    final = _flat(model.actor)
    np.testing.assert_allclose(final, expected, rtol=1e-5, atol=1e-6)
    # the actor kept learning over the window, so the average is not its last point
    assert np.abs(record.at_end - final).max() > 100 * np.abs(final - expected).max()
    model.save(tmp_path / "m")
    np.testing.assert_array_equal(_flat(CAPSTD3.load(tmp_path / "m").actor), final.astype(np.float32).astype(np.float64))
    # the raw final model is kept, and the callback only read the actor: training without it is the same
    np.testing.assert_array_equal(_flat(CAPSTD3.load(tmp_path / RAW_FINAL_MODEL).actor), record.at_end)
    plain = _pendulum(learning_rate=3e-3)
    plain.learn(300)
    np.testing.assert_array_equal(_flat(plain.actor), record.at_end)


def test_a_run_that_ends_before_the_start_keeps_its_actor():
    model = _pendulum()
    averaging, record = ActorAveragingCallback(halflife_steps=40, start_fraction=0.9), RecordActor()
    averaging.start_step = 10_000  # as a resumed run's restored state would say
    model.learn(120, callback=CallbackList([averaging, record]))
    assert averaging.start_step == 10_000 and averaging.average is None
    np.testing.assert_array_equal(_flat(model.actor), record.at_end)
    assert np.abs(record.at_end - record.weights[0]).max() > 0  # it did train


@pytest.mark.parametrize("kwargs, message", [(dict(halflife_steps=0), "halflife_steps"), (dict(start_fraction=1.0), "start_fraction")])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ActorAveragingCallback(**kwargs)


def _agent_flat(model, i: int) -> np.ndarray:
    return _flat(model.actor.agent_network(i))


class RecordAgents(BaseCallback):
    """Each agent's flattened actor weights at every step and at the end (before the swap: first in the list)."""

    def __init__(self) -> None:
        super().__init__()
        self.steps: list[int] = []
        self.weights: list[list[np.ndarray]] = []

    def _on_step(self) -> bool:
        self.steps.append(self.model.num_timesteps)
        self.weights.append([_agent_flat(self.model, i) for i in range(2)])
        return True

    def _on_training_end(self) -> None:
        self.at_end = [_agent_flat(self.model, i) for i in range(2)]


def test_only_the_named_agents_are_averaged():
    import gymnasium as gym

    from sb3_quadmarl import MATD3

    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mode="ctde", learning_starts=50, seed=0, learning_rate=3e-3)
    record, averaging = RecordAgents(), ActorAveragingCallback(halflife_steps=40, start_fraction=0.5, agents=[0])
    model.learn(160, callback=CallbackList([record, averaging]))
    tau, expected = 1.0 - 0.5 ** (1 / 40), None
    for step, (w0, _) in zip(record.steps, record.weights):
        if step >= 80:
            expected = w0.copy() if expected is None else (1 - tau) * expected + tau * w0
    np.testing.assert_allclose(_agent_flat(model, 0), expected, rtol=1e-5, atol=1e-6)
    assert np.abs(record.at_end[0] - expected).max() > 100 * np.abs(_agent_flat(model, 0) - expected).max()
    np.testing.assert_array_equal(_agent_flat(model, 1), record.at_end[1])  # the yaw agent flies its last actor
    assert np.abs(record.weights[0][1] - record.at_end[1]).max() > 0  # and it did train


@pytest.mark.parametrize("agents", [[], [0, 0], [-1], [True]])
def test_bad_agent_lists_are_refused(agents):
    with pytest.raises(ValueError, match="agents"):
        ActorAveragingCallback(agents=agents)


def test_agents_need_a_multi_agent_actor_with_that_index():
    import gymnasium as gym

    from sb3_quadmarl import MATD3

    with pytest.raises(ValueError, match="multi-agent actor"):
        _pendulum().learn(10, callback=ActorAveragingCallback(agents=[0]))
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), mode="ctde", learning_starts=5, seed=0)
    with pytest.raises(ValueError, match="2 agents"):
        model.learn(10, callback=ActorAveragingCallback(agents=[2]))
