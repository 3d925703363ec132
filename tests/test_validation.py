"""Validation at the door: one table of ranges (sb3_quadmarl/validation.py), read by gym.make,
train.py's pre-check and evaluate.py, and a one-line error naming the option and the value for
each case the audit found (no mocks: real gym.make, train.py prepare()/main, evaluate.py main)."""

import importlib.util
import math
from dataclasses import fields
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from sb3_quadmarl import CAPSTD3, MATD3, QuadrotorVecEnv, validation, zoo
from sb3_quadmarl.envs.config import TIME_LIMIT, InitialStateDistribution, QuadrotorEnvConfig
from sb3_quadmarl.evaluation import ProtocolConfig
from sb3_quadmarl.experiments.plan import load_plan

ROOT = Path(__file__).resolve().parent.parent


def _script(name: str):
    """train.py / evaluate.py as modules (their real prepare() and main())."""
    spec = importlib.util.spec_from_file_location(f"{name}_script", ROOT / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


train, evaluate = _script("train"), _script("evaluate")


def _one_line(message: str) -> str:
    assert "\n" not in message.strip(), message
    return message


# ---- the table --------------------------------------------------------------------------------


@pytest.mark.parametrize("section, cls", [("env", QuadrotorEnvConfig), ("init", InitialStateDistribution), ("protocol", ProtocolConfig)])
def test_every_option_has_exactly_one_row(section, cls):
    gym_make_keys = {TIME_LIMIT} if cls is QuadrotorEnvConfig else set()  # gym.make's own, not a field
    assert set(validation.RANGES[section]) == {f.name for f in fields(cls)} | gym_make_keys


def test_every_hyperparameter_row_is_a_key_something_accepts():
    accepted = set(zoo.ZOO_KEYS)
    for algo in zoo.CLI_ALGOS:
        accepted |= zoo._accepted_kwargs(zoo.algorithm_class(algo))
    assert set(validation.RANGES["hyperparameter"]) <= accepted


def test_every_shipped_config_and_the_defaults_pass():
    QuadrotorEnvConfig(), InitialStateDistribution(), ProtocolConfig()
    algo_of = {"td3": "td3", "quickstart": None}  # caps_td3*.yml are caps_td3's, the rest matd3's
    for path in sorted(zoo.CONFIG_DIR.glob("*.yml")):
        data = yaml.safe_load(path.read_text())
        if "budgets" in data:  # a plan of benchmarks/reproduce.py, not a zoo config: each arm over its recipe
            plan = load_plan(next(iter(data["budgets"])), path)
            for run in plan.runs:
                entry = {**yaml.safe_load(run.method.conf_path.read_text())[run.method.env], **run.overrides}
                zoo.check_hyperparams(run.method.algo, entry, f"{path.name} ({run.name})")
                zoo.check_env_kwargs(run.method.env, entry.get("env_kwargs"), f"{path.name} ({run.name})")
            continue
        for env_id, entry in data.items():
            algo = algo_of.get(path.stem, "caps_td3" if path.stem.startswith("caps_td3") else "matd3") or zoo.DEFAULT_ALGO[env_id]
            zoo.check_hyperparams(algo, dict(entry), path.name)
            zoo.check_env_kwargs(env_id, entry.get("env_kwargs"), path.name)


def test_a_row_names_its_range_and_the_value():
    with pytest.raises(ValueError) as info:
        validation.check("hyperparameter", "gamma", 1.5)
    assert _one_line(str(info.value)) == "hyperparameter gamma must be a finite number in (0, 1] (the discount factor), got 1.5"
    for good in ("lin_3e-4", 3e-4, lambda progress: 3e-4 * progress):
        validation.check("hyperparameter", "learning_rate", good)
    for good in (1, (4, "step"), [1, "episode"]):
        validation.check("hyperparameter", "train_freq", good)
    validation.check("hyperparameter", "gradient_steps", -1)
    validation.check("hyperparameter", "lambda_t", [0.6, 0.04])  # one per agent


# ---- env options: gym.make and train.py's pre-check ----------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"k_x_abs": float("nan")}, "env option k_x_abs must be a finite number >= 0 (a reward weight), got nan"),
        ({"k_x_abs": -1.0}, "env option k_x_abs must be a finite number >= 0"),
        ({"k_x_abs": "3"}, "env option k_x_abs must be a finite number >= 0 (a reward weight), got '3'"),
        ({"alpha": True}, "env option alpha must be a finite number"),
        ({"randomization_spread": -0.1}, "env option randomization_spread must be a finite number in [0, 1)"),
        ({"dt": 0.0}, "env option dt must be a finite number > 0"),
        ({"domain_randomization": "yes"}, "env option domain_randomization must be true or false"),
        ({"init": {"velocity": -1}}, "init option velocity must be a finite number >= 0 (a half-width [m/s]), got -1"),
        ({"init": {"hover_probability": 1.5}}, "init option hover_probability must be a finite number in [0, 1]"),
        ({"init": {"position": 1.2}}, "init option position must be < the flight bound x_lim = 1.0"),
        ({"init": {"body_rate": 7.0}}, "init option body_rate must be < the flight bound W_lim = 6.28"),
        ({"init": [0.1]}, "env option init must be a dict of options"),
    ],
)
def test_bad_env_options_are_refused_by_gym_make_and_the_pre_check(kwargs, message):
    with pytest.raises(ValueError) as info:
        gym.make("QuadrotorSARL-v0", **kwargs)
    assert _one_line(str(info.value)).startswith(message), info.value
    with pytest.raises(zoo.ConfigError, match=message.split(" must")[0]):
        zoo.check_env_kwargs("QuadrotorSARL-v0", kwargs, "here")


def test_the_pre_check_refuses_a_bad_env_option_from_the_flags_and_from_the_file(tmp_path):
    with pytest.raises(zoo.ConfigError, match=r"env option randomization_spread .* got -0.1$"):
        train.prepare(["--algo", "caps_td3", "--env-kwargs", "randomization_spread:-0.1"])
    conf = tmp_path / "c.yml"
    conf.write_text("QuadrotorSARL-v0:\n  n_timesteps: 100\n  env_kwargs: {k_x_abs: .nan}\n")
    with pytest.raises(zoo.ConfigError, match=r"c.yml \[QuadrotorSARL-v0\]: env_kwargs: env option k_x_abs .* got nan$"):
        train.prepare(["--algo", "caps_td3", "--conf-file", str(conf)])


def test_the_time_limit_is_checked_and_kept_out_of_the_eval_env():
    with pytest.raises(zoo.ConfigError, match=r"env option max_episode_steps must be an integer >= 1 .* got 0$"):
        zoo.check_env_kwargs("QuadrotorMARL-v0", {"max_episode_steps": 0}, "here")
    with pytest.raises(zoo.ConfigError, match=r"unknown env option\(s\) \['k_W3'\]"):  # a fixed weight of the paper's
        zoo.check_env_kwargs("QuadrotorMARL-v0", {"k_W3": 0.1}, "here")
    argv = train.prepare(["--algo", "matd3", "--env", "QuadrotorMARL-v0", "--env-kwargs", "max_episode_steps:500", "k_x_abs:3.0"])
    eval_kwargs = argv[argv.index("--eval-env-kwargs") + 1:]
    assert sorted(eval_kwargs) == ["domain_randomization:False", "k_x_abs:3.0"]  # evaluated over the registered 10 s


def test_physics_is_checked_against_the_backend_registry_before_anything_runs():
    with pytest.raises(zoo.ConfigError, match=r"env option physics: unknown physics backend 'warp'; available: \['ode', 'pybullet'\]"):
        zoo.check_env_kwargs("QuadrotorSARL-v0", {"physics": "warp"}, "here")


# ---- hyperparameters: train.py's pre-check -------------------------------------------------------


@pytest.mark.parametrize(
    "line, message",
    [
        ("gamma: 1.5", "hyperparameter gamma must be a finite number in (0, 1] (the discount factor), got 1.5"),
        ("tau: -0.3", "hyperparameter tau must be a finite number in (0, 1] (the Polyak coefficient of the target update), got -0.3"),
        ("tau: fast", "hyperparameter tau must be a finite number in (0, 1] (the Polyak coefficient of the target update), got 'fast'"),
        ("batch_size: big", "hyperparameter batch_size must be an integer >= 1, got 'big'"),
        ("batch_size: 0", "hyperparameter batch_size must be an integer >= 1, got 0"),
        ("buffer_size: 1.5", "hyperparameter buffer_size must be an integer >= 1, got 1.5"),
        ("learning_starts: -1", "hyperparameter learning_starts must be an integer >= 0"),
        ("policy_delay: true", "hyperparameter policy_delay must be an integer >= 1, got True"),
        ("learning_rate: -3.0e-4", "hyperparameter learning_rate must be a finite number > 0 or 'lin_<value>'"),
        ("learning_rate: .inf", "hyperparameter learning_rate must be a finite number > 0"),
        ("learning_rate: lin_-1.0", "hyperparameter learning_rate must be a finite number > 0 or 'lin_<value>' (the initial learning rate), got 'lin_-1.0'"),
        ("noise_std: -0.3", "hyperparameter noise_std must be a finite number >= 0"),
        ("lambda_t: [0.6, -0.1]", "hyperparameter lambda_t must be a finite number >= 0, or a list of such (one per agent)"),
        ("n_timesteps: -5", "hyperparameter n_timesteps must be an integer > 0"),
        ("learning_rate: 1e-4", "learning_rate = '1e-4' is read as a string"),  # numeric strings, as before
    ],
)
def test_out_of_range_hyperparameters_fail_the_pre_check(tmp_path, line, message):
    conf = tmp_path / "c.yml"
    body = "" if line.startswith("n_timesteps") else "  n_timesteps: 100\n"
    conf.write_text(f"QuadrotorSARL-v0:\n{body}  {line}\n")
    with pytest.raises(zoo.ConfigError) as info:
        train.prepare(["--algo", "caps_td3", "--conf-file", str(conf)])
    assert _one_line(str(info.value)) == f"{conf} [QuadrotorSARL-v0]: {message}" or message in str(info.value), info.value


def test_out_of_range_overrides_fail_the_pre_check():
    for override, message in (("gamma:1.5", "hyperparameter gamma .* got 1.5$"), ("tau:-0.3", "hyperparameter tau .* got -0.3$"),
                              ("tau:fast", r"-params tau:fast: 'fast' does not evaluate as a Python value \(NameError")):
        with pytest.raises(zoo.ConfigError, match=message):
            train.prepare(["--algo", "caps_td3", "-params", override])


@pytest.mark.parametrize("n", ["-5", "0", "-1"])
def test_a_non_positive_budget_is_refused_not_replaced_by_the_configs(n):
    with pytest.raises(zoo.ConfigError, match=rf"^-n/--n-timesteps must be an integer > 0 \(env steps to train\), got {n}$"):
        train.prepare(["--algo", "caps_td3", "-n", n])
    with pytest.raises(zoo.ConfigError, match="-n/--n-timesteps"):
        train.prepare([f"--n-timesteps={n}"])
    assert "-n" in train.prepare(["--algo", "caps_td3", "-n", "50"])


def test_train_main_exits_2_on_a_negative_budget_and_makes_no_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert train.main(["--algo", "caps_td3", "-n", "-5"]) == 2
    assert "-n/--n-timesteps must be an integer > 0" in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


# ---- the env at reset and step -------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ["QuadrotorSARL-v0", "QuadrotorMARL-v0"])
def test_a_complex_action_is_refused_not_cast(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.complex128) + 0.5j
    with pytest.raises(ValueError, match=r"action must be real numbers \(float or int\), got dtype complex128"):
        env.step(action)
    vec = QuadrotorVecEnv("sarl", 2)
    vec.reset()
    with pytest.raises(ValueError, match="dtype complex"):
        vec.step(np.zeros((2, 4), np.complex64))
    env.step(np.zeros(env.action_space.shape, np.int64))  # integers are real numbers


@pytest.mark.parametrize(
    "state, goal, message",
    [
        ({"x": [1.5, 0.0, 0.0]}, None, r"reset option state x = \[1.5, 0.0, 0.0\] is outside the flight bounds: .* under x_lim = 1.0"),
        ({"x": [3.0, 0.0, 0.0]}, {"x": [2.2, 0.0, 0.0]}, None),  # 0.8 m from a moved goal: inside
        ({"x": [0.0, 0.9, 0.0]}, {"b1": [0.0, 1.0, 0.0]}, None),
        ({"v": [0.0, 0.0, -2.5]}, None, r"reset option state v = .* under v_lim = 2.0"),
        ({"W": [0.0, 0.0, 7.0]}, None, r"reset option state W = .* under W_lim"),
    ],
)
def test_a_start_outside_the_flight_bounds_is_refused_at_reset(state, goal, message):
    env = gym.make("QuadrotorSARL-v0", domain_randomization=False)
    options = {"state": state, **({"goal": goal} if goal else {})}
    if message is None:
        env.reset(options=options)
        assert not env.step(np.zeros(4, np.float32))[2]  # not a crash on step 1
        return
    with pytest.raises(ValueError, match=message) as info:
        env.reset(options=options)
    _one_line(str(info.value))


# ---- evaluation: ProtocolConfig and evaluate.py -----------------------------------------------


def test_protocol_config_checks_its_fields():
    with pytest.raises(ValueError, match="protocol option duration_s must be a finite number > 0"):
        ProtocolConfig(duration_s=0.0)
    with pytest.raises(ValueError, match=r"protocol option yaw0_deg .* got \(nan,\)"):
        ProtocolConfig(yaw0_deg=(math.nan,))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--duration", "0"], "--duration must be a finite number > 0 (episode length [s]), got 0.0"),
        (["--yaw0", "nan"], "--yaw0 must be a non-empty list of finite numbers (initial heading errors [deg]), got [nan]"),
        (["--goal-x", "0", "inf", "0"], "--goal-x must be 3 finite numbers"),
        (["--n-starts", "0"], "--n-starts must be an integer >= 1"),
    ],
)
def test_evaluate_refuses_bad_protocol_flags(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        evaluate.main(argv)
    assert info.value.code == 2 and message in capsys.readouterr().err


def test_evaluate_refuses_a_duration_under_one_step(capsys):
    assert evaluate.main(["--duration", "0.001"]) == 2
    assert "protocol duration_s = 0.001 s is shorter than one control step (dt = 0.005 s)" in capsys.readouterr().err


def test_evaluate_checks_its_output_paths_before_flying(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    for flag, path, message in (("--json", blocker / "out.json", "is a file, not a folder"), ("--plot", tmp_path, "is a directory"),
                                ("--json", blocker / "deeper" / "out.json", "is a file, not a folder")):
        with pytest.raises(SystemExit) as info:  # from the flags: no protocol was flown
            evaluate.parse_args([flag, str(path)])
        err = capsys.readouterr().err
        assert info.value.code == 2 and f"{flag} {path}: " in err and message in err, err
    evaluate.parse_args(["--json", str(tmp_path / "new" / "out.json")])  # folders still to make are fine


@pytest.fixture(scope="module")
def caps_zip(tmp_path_factory) -> Path:
    """A small CAPSTD3 (SARL) model .zip, never trained."""
    path = tmp_path_factory.mktemp("model") / "caps.zip"
    CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"), buffer_size=10, learning_starts=10, policy_kwargs={"net_arch": [8]}).save(path)
    return path


def test_evaluate_refuses_a_truncated_zip_and_a_folder_in_one_line(caps_zip, tmp_path, capsys):
    cut = tmp_path / "cut.zip"
    cut.write_bytes(caps_zip.read_bytes()[:-200])
    assert evaluate.main(["--model", str(cut), "--algo", "caps_td3"]) == 2
    err = capsys.readouterr().err
    assert _one_line(err) and f"model {cut} is not a complete Stable-Baselines3 model .zip" in err and "truncated" in err
    assert evaluate.main(["--model", str(tmp_path), "--algo", "caps_td3"]) == 2
    assert f"--model {tmp_path} is a directory; give the model .zip" in capsys.readouterr().err


def test_a_capstd3_zip_loaded_as_matd3_is_named(caps_zip, capsys):
    with pytest.raises(ValueError, match=rf"^model {caps_zip} is a CAPSTD3 model \(policy CAPSTD3Policy\), not MATD3; load it with CAPSTD3$"):
        MATD3.load(caps_zip)  # what the zoo's enjoy / record_video / train.py -i call
    with pytest.raises(ValueError, match="is not a complete Stable-Baselines3 model .zip"):
        CAPSTD3.load(_cut(caps_zip))
    assert CAPSTD3.load(caps_zip.with_suffix("")).policy is not None  # SB3's own "path without .zip" still loads
    assert evaluate.main(["--model", str(caps_zip), "--algo", "matd3", "--env", "QuadrotorMARL-v0"]) == 2
    assert "was saved by caps_td3 (policy CAPSTD3Policy), not matd3; pass --algo caps_td3" in capsys.readouterr().err


def _cut(path: Path) -> Path:
    cut = path.with_name("cut_for_load.zip")
    cut.write_bytes(path.read_bytes()[:-200])
    return cut
