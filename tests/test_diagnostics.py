"""The diagnostics in benchmarks/ (steady_state.py's load_run, which hover_hold.py shares): a clear
error on a missing model."""

import importlib.util
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _steady_state():
    spec = importlib.util.spec_from_file_location("steady_state", ROOT / "benchmarks" / "steady_state.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["steady_state"] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("which", ["final_raw", "best_protocol", "best"])
def test_load_run_names_a_missing_model(tmp_path: Path, which: str) -> None:
    steady_state = _steady_state()
    saved = tmp_path / "QuadrotorMARL-v0"
    saved.mkdir()
    (saved / "args.yml").write_text(yaml.safe_dump({"algo": "matd3", "env": "QuadrotorMARL-v0"}))
    (saved / "config.yml").write_text(yaml.safe_dump({"env_kwargs": {"k_x_abs": 3.0}}))
    with pytest.raises(SystemExit, match=f"no {which} model in .*does not exist"):
        steady_state.load_run(tmp_path, which)



def _benchmark(name: str):
    """benchmarks/<name>.py as a module (after steady_state, which it imports by name, as benchmarks/ runs it)."""
    _steady_state()
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # error_budget.py imports released_actor.py by name
    spec.loader.exec_module(module)
    return module


def test_the_released_actors_adapter_builds_their_observation_and_maps_their_commands() -> None:
    """benchmarks/released_actor.py: gym-rotor's o1 = (e_x, e_v / 2, b3, (W1 b1 + W2 b2) / pi, e_Ix) and
    o2 = (b1, W3 / pi, e_b1 / pi, e_Ib1) from this env's observation, their integrals restarted where an
    episode starts, and their N / N m commands in this env's action scale, clipped at the motors."""
    import numpy as np
    import torch as th

    from sb3_quadmarl.dynamics.so3 import rotation_z
    from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

    released = _benchmark("released_actor")
    out = {"f": 0.5, "tau": 0.05, "M3": 0.5}  # tanh outputs; M3 = 0.5 N m is twice what the motors make
    weights = []
    for n_in, width, n_out, values in ((15, 16, 4, [out["f"], out["tau"], -out["tau"], 0.0]), (6, 8, 1, [out["M3"]])):
        sd = {f"fc{i}.{p}": th.zeros(shape) for i, p, shape in ((1, "weight", (width, n_in)), (1, "bias", (width,)), (2, "weight", (width, width)),
                                                                   (2, "bias", (width,)), (3, "weight", (n_out, width)))}
        sd["fc3.bias"] = th.atanh(th.tensor(values, dtype=th.float32))
        weights.append(sd)
    env = QuadrotorVecEnv("marl", 1, domain_randomization=False)
    R, W, x, v = rotation_z(np.deg2rad(60.0)), np.array([0.5, -0.3, 1.2]), np.array([0.1, -0.2, 0.05]), np.array([0.4, 0.0, -0.2])
    env.set_options([{"state": {"x": x, "v": v, "R": R, "W": W}}])
    obs = env.reset().astype(np.float64)
    policy = released.ReleasedCTDE(weights, env.config)
    o1, o2 = policy.observations(obs, np.array([True]))
    dt = env.config.dt
    w12 = (W[0] * R[:, 0] + W[1] * R[:, 1]) / np.pi
    np.testing.assert_allclose(o1[0], np.concatenate([x, v / 2.0, R[:, 2], w12, x * dt / 2.0 / 10.0]), atol=2e-6, rtol=0)
    np.testing.assert_allclose(o2[0], np.concatenate([R[:, 0], [W[2] / np.pi, 60.0 / 180.0, np.deg2rad(60.0) * dt / 2.0 / 10.0]]), atol=2e-6, rtol=0)
    o1_next, _ = policy.observations(obs, np.array([False]))  # one more step of the trapezoid, leak 0.1 /s
    I1 = x * dt / 2.0
    np.testing.assert_allclose(o1_next[0, 12:], (I1 + (x + (-0.1 * I1 + x)) * dt / 2.0) / 10.0, atol=2e-7, rtol=0)
    np.testing.assert_allclose(policy.observations(obs, np.array([True]))[0], o1, atol=1e-12)  # a new episode starts afresh
    action, _ = policy.predict(obs[0])
    p = env.config.nominal
    f = 4.0 * ((p.T_max - p.T_min) / 2.0 * out["f"] + (p.T_max + p.T_min) / 2.0)
    expected = np.clip(env.core.task.physical_to_action(np.array([f, out["tau"], -out["tau"], 0.0, out["M3"]])), -1.0, 1.0)
    np.testing.assert_allclose(action, expected, atol=1e-6)
    assert action[4] == 1.0 and 0.0 < action[1] < 1.0
    env.close()


def test_the_error_budget_splits_the_protocols_own_means() -> None:
    """The windows' shares add up to the whole-flight means, and those are the protocol's figures
    for the same policy (the geometric controller: fast and deterministic); the agents' rewards
    are the env's own, step for step."""
    import numpy as np

    from sb3_quadmarl.controllers import GeometricController
    from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
    from sb3_quadmarl.evaluation.protocol import ProtocolConfig, protocol_starts, run_protocol

    error_budget = _benchmark("error_budget")
    env = QuadrotorVecEnv("marl", 1)
    controller = GeometricController(env)
    env.close()
    out = error_budget.budget(controller, {}, gamma=1.0)
    (row,) = run_protocol(controller, "marl", ProtocolConfig(yaw0_deg=(30.0,)))
    assert np.allclose(out["discounted_return"], np.sum([w["reward_sum"] for w in out["windows"]], axis=0))
    flight = QuadrotorVecEnv("marl", 100, max_episode_steps=10**6, domain_randomization=False)
    flight.set_options(protocol_starts(ProtocolConfig(), 30.0))
    obs, total = flight.reset(), np.zeros(2)
    for _ in range(1400):  # 7 s at 200 Hz
        obs, _, _, infos = flight.step(controller.predict(obs, deterministic=True)[0])
        total += np.mean([info["agent_rewards"] for info in infos], axis=0)
    assert np.allclose(out["discounted_return"], total) and total[1] > 0.9 * 1400
    assert np.isclose(out["ex_cm"], row.ex_cm) and np.isclose(out["eb1_deg"], row.eb1_deg)
    assert np.isclose(sum(w["ex_share_cm"] for w in out["windows"]), out["ex_cm"])
    assert np.isclose(sum(w["eb1_share_deg"] for w in out["windows"]), out["eb1_deg"])
    first, last = out["windows"][0], out["windows"][-1]
    assert first["eb1_deg"] > 20 > 0.1 > last["eb1_deg"]  # the turn from 30 deg is over within 2 s
    with pytest.raises(ValueError, match="windows must run from 0 to the protocol's 7.0 s"):
        error_budget.budget(controller, {}, windows=(0.0, 1.0, 5.0))


def test_the_error_budget_rescores_the_same_flights_under_another_reward(monkeypatch) -> None:
    """A reward weight changes what the agents earn, never the flight; a malformed override is refused."""
    import numpy as np

    from sb3_quadmarl.controllers import GeometricController
    from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

    error_budget = _benchmark("error_budget")
    env = QuadrotorVecEnv("marl", 1)
    controller = GeometricController(env)
    env.close()
    paper, rescored = error_budget.budget(controller, {}), error_budget.budget(controller, {"k_W3": 0.0})
    assert (paper["ex_cm"], paper["eb1_deg"]) == (rescored["ex_cm"], rescored["eb1_deg"])
    assert paper["discounted_return"][0] == rescored["discounted_return"][0]  # the translation reward has no e_W3
    assert paper["discounted_return"][1] != rescored["discounted_return"][1]
    monkeypatch.setattr(sys, "argv", ["error_budget.py", "geometric", "--env-kwargs", "k_W3"])
    with pytest.raises(SystemExit, match="--env-kwargs k_W3: '' does not evaluate as a Python value"):
        error_budget.main()
    monkeypatch.setattr(sys, "argv", ["error_budget.py", "geometric", "--gamma", "1.5"])
    with pytest.raises(SystemExit, match=r"--gamma is a discount in \[0, 1\], got 1.5"):
        error_budget.main()
    monkeypatch.setattr(sys, "argv", ["error_budget.py", "geometric", "--env-kwargs", "k_W4:0.1"])
    with pytest.raises(SystemExit, match="--env-kwargs: env_kwargs: .*k_W4"):
        error_budget.main()


def test_the_error_budget_can_feed_the_integrals_as_zero_from_a_time_on(monkeypatch) -> None:
    """``--mask-integral-after``: the policy sees e_Ix and e_Ib1 as they are until then and as 0 after,
    every other column untouched; a time outside the protocol is refused."""
    import numpy as np

    from sb3_quadmarl.controllers import GeometricController
    from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

    error_budget = _benchmark("error_budget")
    env = QuadrotorVecEnv("marl", 1)
    columns = [*env.observation_columns["e_Ix"], *env.observation_columns["e_Ib1"]]
    controller = GeometricController(env)
    env.close()
    seen = []

    class Recording:  # the controller, with what it was fed kept
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            seen.append(obs.copy())
            return controller.predict(obs, state, episode_start, deterministic)

    out = error_budget.budget(error_budget.IntegralMasked(Recording(), columns, after_steps=400), {})
    assert len(seen) == 1400 and out["windows"][-1]["eb1_deg"] < 0.1
    before, after = np.array(seen[:400]), np.array(seen[400:])
    assert np.abs(before[:, :, columns]).max() > 1e-3  # the turn winds the integrals up
    assert np.all(after[:, :, columns] == 0.0)
    others = [c for c in range(after.shape[2]) if c not in columns]
    assert np.abs(after[:, :, others]).max() > 0.0
    monkeypatch.setattr(sys, "argv", ["error_budget.py", "geometric", "--mask-integral-after", "8"])
    with pytest.raises(SystemExit, match="--mask-integral-after is a time within the protocol's 7.0 s, got 8.0"):
        error_budget.main()


def test_the_yaw_sweep_shows_an_equivariant_actor_stuck_where_its_net_saturates() -> None:
    """The sweep reads the yaw agent's M3 over the heading; an equivariant actor's M3 is odd in psi,
    and a plain net pushed to one tanh bound on both mirror images averages to M3 = 0 everywhere."""
    import gymnasium as gym
    import numpy as np
    import torch as th

    from sb3_quadmarl.caps_td3 import CAPSTD3
    from sb3_quadmarl.matd3 import MATD3

    yaw_sweep = _benchmark("yaw_sweep").yaw_sweep
    kw = dict(learning_starts=0, buffer_size=100, policy_kwargs=dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[16, 16]), seed=0)
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[False, True], **kw)
    row = yaw_sweep(model)
    m3 = np.array(row["M3"])
    assert row["equivariant"] and row["psi_deg"][0] == -180 and row["psi_deg"][-1] == 180
    np.testing.assert_allclose(m3, -m3[::-1], atol=1e-4)  # odd in psi: the mirror through the heading
    assert row["still_fraction"] < 0.5 and not np.allclose(row["plain_net"], m3)
    with th.no_grad():
        model.actor.agents[-1].net[-2].bias.fill_(20.0)  # both images at tanh = 1
    stuck = yaw_sweep(model)
    assert stuck["still_fraction"] == 1.0 and np.allclose(stuck["plain_net"], 1.0, atol=1e-3)
    assert max(stuck["grad_norm"]) < 1e-6 < min(row["grad_norm"][k] for k, d in enumerate(row["psi_deg"]) if d != 0)  # no gradient
    pre = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[False, True], equivariant_average="pre_tanh", **kw)
    pre.actor.load_state_dict(model.actor.state_dict())  # the same saturated net, averaged before its tanh
    unstuck = yaw_sweep(pre)
    assert unstuck["average"] == "pre_tanh" and stuck["average"] == "output"
    assert np.allclose(unstuck["plain_net"], 1.0, atol=1e-3) and min(g for g, d in zip(unstuck["grad_norm"], unstuck["psi_deg"]) if abs(d) == 90) > 1e-2
    plain = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), **kw)
    assert not yaw_sweep(plain)["equivariant"]
    sarl = CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), learning_starts=0, buffer_size=100, seed=0)
    with pytest.raises(ValueError, match=r"yaw_sweep needs a MARL model whose yaw agent observes \['b1', 'e_W3', 'e_b1', 'e_Ib1'\], got a CAPSTD3"):
        yaw_sweep(sarl)


@pytest.mark.parametrize("yaw0", [30.0, 150.0])
def test_steady_state_flies_from_the_protocols_heading_it_is_given(yaw0: float) -> None:
    """``--yaw0``: the diagnostics' flights start from that heading error (the turn from 150 deg
    is where the learned yaw actors lose the PyBullet heading target)."""
    import gymnasium as gym
    import numpy as np

    from sb3_quadmarl.matd3 import MATD3

    steady_state = _steady_state()
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), learning_starts=0, buffer_size=100, seed=0,
                  policy_kwargs=dict(critic_net_arch=[16, 16]))
    run = steady_state.Run(model, "marl", {"domain_randomization": False}, yaw0_deg=yaw0)
    env, _, _, crash_s = steady_state.fly(run, 3, 0.01)  # two steps: still at the start's heading
    np.testing.assert_allclose(np.rad2deg(np.abs(env.core.true_err.e_b1)), yaw0, atol=1.0)
    assert np.isnan(crash_s).all()


def test_steady_state_reads_the_target_critic_and_the_twins_mean_and_flies_on_with_target_noise() -> None:
    """The yaw diagnostics' other critics and the noisy true gradient: ``critic="critic_target"``
    reads the target critic (perturbed here, so its gradient differs), the twins' mean's gradient
    is the mean of the twins', and the true dQ/dM3 over draws of shared target noise tends to the noise-free one as the noise does
    (each draw's +-eps pair is the pair it perturbed)."""
    import gymnasium as gym
    import numpy as np
    import torch as th

    from sb3_quadmarl.matd3 import MATD3

    steady_state = _steady_state()
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), learning_starts=0, buffer_size=100, seed=0,
                  policy_kwargs=dict(critic_net_arch=[16, 16]))
    with th.no_grad():  # a target that differs from the critic, as after training
        for p in model.critic_target.parameters():
            p.add_(0.01)
    run = steady_state.Run(model, "marl", {"domain_randomization": False}, yaw0_deg=150.0)
    _, obs, _, _ = steady_state.fly(run, 3, 0.05)
    act = steady_state.actor(model, obs)
    _, g1 = steady_state.agent_q(model, obs, act, 1)
    _, mean = steady_state.agent_q(model, obs, act, 1, twin_mean=True)
    _, target = steady_state.agent_q(model, obs, act, 1, critic="critic_target")
    assert not np.allclose(target, g1)
    a = th.as_tensor(act).requires_grad_(True)
    q = model.critic(th.as_tensor(obs), a)[1]
    twins = [th.autograd.grad(q[k].sum(), a, retain_graph=True)[0].numpy() for k in range(2)]
    np.testing.assert_allclose(g1, twins[0], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(mean, (twins[0] + twins[1]) / 2, rtol=1e-5, atol=1e-7)
    clean = steady_state.rollout_action_gradient(run, 0, 0.05, horizon=40, agent=1, dims=(4,))[0]
    faint = steady_state.rollout_action_gradient(run, 0, 0.05, horizon=40, agent=1, dims=(4,), noise_std=1e-7, draws=3)[0]
    loud = steady_state.rollout_action_gradient(run, 0, 0.05, horizon=40, agent=1, dims=(4,), noise_std=0.3, draws=3)[0]
    np.testing.assert_allclose(faint, clean, rtol=1e-3, atol=1e-6)
    assert not np.allclose(loud, clean, rtol=1e-3, atol=1e-6)


def test_the_mirror_drive_of_an_invariant_critic_is_its_own_gradient_and_the_mirror_gradient_its_negative() -> None:
    """steady_state.mirror_drive: for a critic made invariant under the heading-keeping mirror,
    Q(g o, g a) = Q(o, a), the gradient at the mirror image is -c (M3 changes sign) and the drive
    (c - c(g o)) / 2 is c; for the plain critic the drive is that formula of the two autograd gradients."""
    import gymnasium as gym
    import numpy as np
    import torch as th

    from sb3_quadmarl.matd3 import MATD3

    steady_state = _steady_state()
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), learning_starts=0, buffer_size=100, seed=0,
                  policy_kwargs=dict(critic_net_arch=[16, 16]))
    run = steady_state.Run(model, "marl", {"domain_randomization": False}, yaw0_deg=150.0)
    _, obs, _, _ = steady_state.fly(run, 3, 0.05)
    act = steady_state.actor(model, obs)
    g = model._joint_mirrors[0]
    assert g.name == "y" and g.action_sign[4] == -1
    plain = steady_state.mirror_drive(model, obs, act)
    c = steady_state.agent_q(model, obs, act, 1)[1][:, 4]
    c_mirror = steady_state.agent_q(model, g.obs(th.as_tensor(obs)).numpy(), g.action(th.as_tensor(act)).numpy(), 1)[1][:, 4]
    np.testing.assert_allclose(plain["mirror_dq_dM3"], c_mirror, atol=1e-4)
    np.testing.assert_allclose(plain["drive_dq_dM3"], (c - c_mirror) / 2, atol=1e-4)
    assert not np.allclose(c_mirror, -c, atol=1e-3)  # an untrained critic is not invariant

    class Invariant(th.nn.Module):
        def __init__(self, critic):
            super().__init__()
            self.critic = critic

        def forward(self, o, a):
            return (self.critic(o, a) + self.critic(g.obs(o), g.action(a))) / 2

    model.critic = Invariant(model.critic)
    sym = steady_state.mirror_drive(model, obs, act)
    c_sym = steady_state.agent_q(model, obs, act, 1)[1][:, 4]
    np.testing.assert_allclose(sym["mirror_dq_dM3"], -c_sym, atol=1e-4)
    np.testing.assert_allclose(sym["drive_dq_dM3"], c_sym, atol=1e-4)


@pytest.mark.parametrize("script, flag", [("steady_state", "--target-noise"), ("value_offset_fit", "--noise"), ("value_offset_fit", "--action-noise")])
def test_a_negative_noise_scale_is_refused_by_name(script: str, flag: str) -> None:
    import subprocess

    args = [sys.executable, str(ROOT / "benchmarks" / f"{script}.py"), *(["some_run"] if script == "steady_state" else []), flag, "-0.1"]
    out = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert f"{flag} must be >= 0 (a standard deviation), got -0.1" in out.stderr


def test_the_released_actors_missing_weights_are_named(tmp_path: Path) -> None:
    released = _benchmark("released_actor")
    with pytest.raises(SystemExit, match=r"CTDE_2180\.0k_steps_agent_0_solved_789\.pth does not exist"):
        released.read_weights(None, tmp_path)
    with pytest.raises(SystemExit, match=r"cannot read ACC24:models/CTDE_2180"):
        released.read_weights(tmp_path, None)  # not a git repository
    (tmp_path / "out.json").write_text("{}")
    with pytest.raises(SystemExit, match="out.json exists"):
        released.main(["--models", str(tmp_path), "--json", str(tmp_path / "out.json")])


def test_mix_actors_takes_each_agent_from_its_own_model_file(tmp_path) -> None:
    """benchmarks/mix_actors.py: agent i of the mix flies model file i's agent i, bit for bit; a
    missing file and a wrong number of names are named."""
    import gymnasium as gym
    import torch as th

    from sb3_quadmarl import MATD3

    mix_actors = _benchmark("mix_actors")
    saved = tmp_path / "QuadrotorMARL-v0"
    saved.mkdir()
    (saved / "args.yml").write_text(yaml.safe_dump({"algo": "matd3", "env": "QuadrotorMARL-v0"}))
    (saved / "config.yml").write_text(yaml.safe_dump({"env_kwargs": {}}))
    models = [MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), seed=seed) for seed in (0, 1)]
    models[0].save(tmp_path / "QuadrotorMARL-v0.zip")
    models[1].save(tmp_path / "final_raw_model.zip")

    def flat(net):
        return th.cat([p.detach().flatten() for p in net.parameters()])

    mix = mix_actors.mixed_model(tmp_path, ["final", "final_raw"])
    assert th.equal(flat(mix.actor.agent_network(0)), flat(models[0].actor.agent_network(0)))
    assert th.equal(flat(mix.actor.agent_network(1)), flat(models[1].actor.agent_network(1)))
    assert not th.equal(flat(models[0].actor.agent_network(1)), flat(models[1].actor.agent_network(1)))
    obs = th.as_tensor(gym.make("QuadrotorMARL-v0").reset(seed=0)[0][None], dtype=th.float32)
    with th.no_grad():  # the joint action is each agent's own command
        joint, a0, a1 = mix.actor(obs), models[0].actor(obs), models[1].actor(obs)
    assert th.equal(joint[:, :4], a0[:, :4]) and th.equal(joint[:, 4:], a1[:, 4:])
    with pytest.raises(SystemExit, match="no best_protocol model in .*does not exist"):
        mix_actors.mixed_model(tmp_path, ["final", "best_protocol"])
    with pytest.raises(ValueError, match="2 agents"):
        mix_actors.mixed_model(tmp_path, ["final"])


def test_mix_actors_names_a_single_agent_run(tmp_path) -> None:
    import gymnasium as gym

    from sb3_quadmarl import CAPSTD3

    mix_actors = _benchmark("mix_actors")
    saved = tmp_path / "QuadrotorSARL-v0"
    saved.mkdir()
    (saved / "args.yml").write_text(yaml.safe_dump({"algo": "caps_td3", "env": "QuadrotorSARL-v0"}))
    (saved / "config.yml").write_text(yaml.safe_dump({"env_kwargs": {}}))
    CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), seed=0).save(tmp_path / "QuadrotorSARL-v0.zip")
    with pytest.raises(ValueError, match="not a multi-agent"):
        mix_actors.mixed_model(tmp_path, ["final", "final"])


def test_critic_refit_fits_a_fresh_critic_with_the_option_to_the_buffer_and_leaves_the_actor_alone() -> None:
    """benchmarks/critic_refit.py: the fresh critic has the case's option, the actor and its target
    are the model's actor throughout (policy evaluation), and the TD loss on the buffer falls."""
    import gymnasium as gym
    import torch as th

    from sb3_quadmarl.matd3 import MATD3

    refit = _benchmark("critic_refit")
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), learning_starts=100, batch_size=64, seed=0,
                  policy_kwargs=dict(critic_net_arch=[32, 32]))
    model.learn(400)
    actor = [p.detach().clone() for p in model.actor.parameters()]
    old = [p.detach().clone() for p in model.critic.parameters()]
    refit.fresh_critic(model, {"critic_layer_norm": [False, True]}, seed=1)
    assert model.critic is model.policy.critic and len(model.critic.norm_gains) == 2  # one per hidden layer
    assert len(list(model.critic.parameters())) != len(old)
    th.manual_seed(5)
    batch = model._prepare_batch(model.replay_buffer.sample(256))
    before = model._critic_loss(batch)[0].item()
    refit.fit(model, 300, 64, 1.0, seed=0)
    assert all(th.equal(p, q) for p, q in zip(model.actor.parameters(), actor))
    assert all(th.equal(p, q) for p, q in zip(model.actor_target.parameters(), model.actor.parameters()))
    assert all(not th.equal(p, q) for p, q in zip(model.critic_target.parameters(), model.critic.parameters()))  # Polyak, not a copy
    assert model._critic_loss(batch)[0].item() < 0.5 * before
    refit.fresh_critic(model, {}, seed=1, invariant=True)  # the invariant case: Q(g o, g a) = Q(o, a), exactly
    g = model._joint_mirrors[0]
    obs, act = batch.observations, batch.actions
    assert th.allclose(model.critic(g.obs(obs), g.action(act)), model.critic(obs, act), atol=1e-5)
    assert not th.allclose(model.critic.inner(g.obs(obs), g.action(act)), model.critic.inner(obs, act), atol=1e-3)


@pytest.mark.parametrize("flags, message", [([], "no replay buffer at {run}: the run must be checkpointed with its buffer"),
                                            (["--starts", "0"], "--starts must be >= 1, got 0"),
                                            (["--along", "0.3", "-1"], "--along times must be > 0 s, got [0.3, -1.0]"),
                                            (["--updates", "0"], "--updates must be >= 1, got 0")])
def test_critic_refit_names_a_bad_argument(tmp_path: Path, flags: list[str], message: str) -> None:
    import subprocess

    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "critic_refit.py"), str(tmp_path), *flags], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert message.format(run=tmp_path / "checkpoint" / "replay_buffer.pkl") in out.stderr


def test_heading_floor_trades_the_position_loop_for_the_turn(monkeypatch, tmp_path: Path) -> None:
    """A softer position loop leaves the yaw more of the motors: from 150 deg the softened geometric
    controller turns faster and sits farther from the goal; every setting's gains are written; a bad
    brake or scale is refused by name."""
    import json

    heading_floor = _benchmark("heading_floor")
    out = tmp_path / "floor.json"
    monkeypatch.setattr(sys, "argv", ["heading_floor.py", "--starts", "3", "--yaw0", "150", "--physics", "ode", "--position-scales", "1", "0.25",
                                      "--brakes", "none", "0.7", "--yaw-rate-gains", "0.378", "--json", str(out)])
    heading_floor.main()
    rows = {(r["position_scale"], r["brake"]): r for r in json.loads(out.read_text())}
    assert set(rows) == {(1.0, None), (1.0, 0.7), (0.25, None), (0.25, 0.7)}
    stock, soft = rows[(1.0, None)]["rows"][0], rows[(0.25, None)]["rows"][0]
    assert soft["eb1_deg"] < stock["eb1_deg"] - 0.5 and soft["ex_cm"] > stock["ex_cm"]
    braked = rows[(0.25, 0.7)]
    assert braked["gains"]["yaw_brake"] == pytest.approx(0.7 * braked["yaw_accel"]) and rows[(0.25, None)]["gains"]["yaw_brake"] is None
    assert braked["gains"]["k_x"] == pytest.approx(0.25 * 54.0) and braked["gains"]["k_v"] == pytest.approx(0.5 * 18.3)
    monkeypatch.setattr(sys, "argv", ["heading_floor.py", "--brakes", "fast"])
    with pytest.raises(SystemExit, match="heading_floor.py: error: .*fast"):
        heading_floor.main()
    monkeypatch.setattr(sys, "argv", ["heading_floor.py", "--position-scales", "0"])
    with pytest.raises(SystemExit, match="must be positive"):
        heading_floor.main()
