"""End-to-end: the real train.py / evaluate.py / plots CLIs in subprocesses, tiny budgets."""

import json
import re
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

pytestmark = pytest.mark.slow  # trains models or runs the CLIs end to end

ROOT = Path(__file__).resolve().parent.parent
TINY = ["-n", "300", "--eval-freq", "150", "--eval-episodes", "1", "-tb", "tb", "--seed", "0", "-params", "learning_starts:100"]
PROTOCOL_CB = "callback:[{'sb3_quadmarl.callbacks.ProtocolEvalCallback':{'eval_freq':150,'n_starts':2}}]"


def run(script, *args, cwd, check=True):
    proc = subprocess.run([sys.executable, str(ROOT / script), *args], cwd=cwd, capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"{script} {args} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


def scalars(run_dir: Path) -> set[str]:
    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    return set(acc.Tags()["scalars"])


@pytest.fixture(scope="module")
def ctde_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("ctde")
    run("train.py", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "--save-replay-buffer", *TINY, PROTOCOL_CB, cwd=cwd)
    return cwd


def test_ctde_trains_and_logs_what_matters(ctde_run):
    folder = ctde_run / "logs" / "matd3" / "QuadrotorMARL-v0_1"
    assert (folder / "QuadrotorMARL-v0.zip").exists() and (folder / "evaluations.npz").exists()
    assert (folder / "replay_buffer.pkl").exists()
    config = (folder / "QuadrotorMARL-v0" / "config.yml").read_text()
    assert "ctde" in config and "lambda_m" in config
    tags = scalars(ctde_run / "tb" / "QuadrotorMARL-v0" / "MATD3_1")
    expected = {
        "rollout/translation/ep_rew_mean", "rollout/yaw/ep_rew_mean", "eval/mean_reward", "eval/ex_cm_30deg", "eval/eb1_deg_150deg",
        "train/translation/actor_loss", "train/yaw/critic_loss", "train/yaw/caps_magnitude", "train/learning_rate", "train/noise_scale", "time/fps",
    }
    assert expected <= tags, expected - tags


@pytest.mark.parametrize(
    "algo, env_id, extra, tb_name",
    [
        ("matd3", "QuadrotorMARL-v0", ["--conf-file", str(ROOT / "zoo_configs" / "matd3_dtde.yml")], "MATD3_1"),
        ("caps_td3", "QuadrotorSARL-v0", [], "CAPSTD3_1"),
        ("td3", "QuadrotorSARL-v0", [], "TD3_1"),
    ],
)
def test_other_frameworks_train(tmp_path, algo, env_id, extra, tb_name):
    run("train.py", "--algo", algo, "--env", env_id, *extra, *TINY, cwd=tmp_path)
    assert (tmp_path / "logs" / algo / f"{env_id}_1" / f"{env_id}.zip").exists()
    tags = scalars(tmp_path / "tb" / env_id / tb_name)
    assert {"train/actor_loss", "train/critic_loss", "eval/mean_reward"} <= tags
    if algo == "caps_td3":
        assert {"train/caps_temporal", "train/caps_spatial", "train/caps_magnitude", "train/noise_scale"} <= tags
    if "dtde" in " ".join(extra):
        assert "dtde" in (tmp_path / "logs" / algo / f"{env_id}_1" / env_id / "config.yml").read_text()


def test_training_continues_from_a_saved_model_with_its_buffer(ctde_run):
    model = ctde_run / "logs" / "matd3" / "QuadrotorMARL-v0_1" / "QuadrotorMARL-v0.zip"
    proc = run("train.py", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "-i", str(model), *TINY, cwd=ctde_run)
    assert "Loading replay buffer" in proc.stdout
    assert (ctde_run / "logs" / "matd3" / "QuadrotorMARL-v0_2" / "QuadrotorMARL-v0.zip").exists()


def test_evaluate_the_saved_model_with_table_json_and_plot(ctde_run):
    proc = run("evaluate.py", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "--n-starts", "3", "--json", "row.json", "--plot", "traj.png", "--exp-id", "1", cwd=ctde_run)
    assert "| 30 |" in proc.stdout and "| 150 |" in proc.stdout
    record = json.loads((ctde_run / "row.json").read_text())
    assert [r["yaw0_deg"] for r in record["rows"]] == [30.0, 150.0] and all(r["n_starts"] == 3 for r in record["rows"])
    image = mpimg.imread(ctde_run / "traj.png")
    assert image.shape[0] > 300 and image.std() > 0.05  # a real figure, not a blank canvas
    again = run("evaluate.py", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "--json", "row.json", cwd=ctde_run, check=False)
    assert again.returncode == 2 and "exists" in again.stderr  # nothing saved is overwritten


def test_evaluate_refuses_a_model_for_another_env(ctde_run):
    model = ctde_run / "logs" / "matd3" / "QuadrotorMARL-v0_1" / "QuadrotorMARL-v0.zip"
    proc = run("evaluate.py", "--model", str(model), "--algo", "matd3", "--env", "QuadrotorSARL-v0", cwd=ctde_run, check=False)
    assert proc.returncode == 2 and "observation_space" in proc.stderr
    bad_option = run("evaluate.py", "--env", "QuadrotorSARL-v0", "--env-kwargs", "k_typo:1.0", cwd=ctde_run, check=False)
    assert bad_option.returncode == 2 and "k_typo" in bad_option.stderr
    missing = run("evaluate.py", "--model", "nope.zip", "--algo", "matd3", "--env", "QuadrotorMARL-v0", cwd=ctde_run, check=False)
    assert missing.returncode == 2 and "does not exist" in missing.stderr


def test_evaluate_with_the_env_options_the_model_was_trained_with(tmp_path):
    run("train.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "--env-kwargs", "alpha:1.0", "k_x_abs:3.0", *TINY, cwd=tmp_path)
    ok = run("evaluate.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "--n-starts", "2", "--env-kwargs", "alpha:1.0", "k_x_abs:3.0", cwd=tmp_path)
    assert "| 150 |" in ok.stdout
    refused = run("evaluate.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "--n-starts", "2", "--env-kwargs", "k_v:1.0", cwd=tmp_path, check=False)
    assert refused.returncode == 2 and "k_v" in refused.stderr  # a weight that is the paper's constant, not an option


def test_max_episode_steps_shortens_the_training_episodes(tmp_path):
    """gym.make's time limit reaches the training env inside the zoo's Monitor, which counts its episodes."""
    run("train.py", "--algo", "matd3", "--env", "QuadrotorMARL-v0", *TINY, "--env-kwargs", "max_episode_steps:60", cwd=tmp_path)
    (monitor,) = tmp_path.glob("logs/matd3/*/0.monitor.csv")
    lengths = [int(line.split(",")[1]) for line in monitor.read_text().splitlines()[2:]]
    assert max(lengths) == 60 and len(lengths) >= 300 // 60


def test_learning_curve_plot_over_seeds(tmp_path):
    for seed in ("0", "1"):
        run("train.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", *TINY[:-4], "--seed", seed, *TINY[-2:], cwd=tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "sb3_quadmarl.plots", "curves", "-f", "logs", "--runs", "caps_td3:QuadrotorSARL-v0", "-o", "curves.png"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    image = mpimg.imread(tmp_path / "curves.png")
    assert image.std() > 0.05


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "config, message",
    [
        ("QuadrotorSARL-v0:\n  n_timesteps: 100\n  policy: MlpPolicy\n  lambda_tt: 0.1\n", "lambda_tt"),
        ("QuadrotorSARL-v0:\n  n_timesteps: 100\n  learning_rate: 1e-4\n", "read as a string"),
        ("QuadrotorSARL-v0:\n  n_timesteps: 100\n  policy_kwargs: 'dict(net_arch=[16'\n", "does not evaluate"),
        ("QuadrotorSARL-v0:\n  n_timesteps: 100\n  policy_kwargs: 'dict(netarch=[16])'\n", "netarch"),
        ("QuadrotorSARL-v0: [1, 2\n", "not valid YAML"),
        ("CartPole-v1:\n  n_timesteps: 100\n", "no entry for QuadrotorSARL-v0"),
        ("QuadrotorSARL-v0:\n  policy: MlpPolicy\n", "n_timesteps"),
        ("QuadrotorSARL-v0:\n  n_timesteps: 100\n  env_kwargs: {k_xx: 1.0}\n", "k_xx"),
    ],
)
def test_bad_configs_fail_fast_and_leave_no_run(tmp_path, config, message):
    conf = _write(tmp_path / "bad.yml", config)
    proc = run("train.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "--conf-file", str(conf), cwd=tmp_path, check=False)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert not (tmp_path / "logs").exists()


def test_bad_flags_fail_fast_and_leave_no_run(tmp_path):
    unknown = run("train.py", "--algo", "ppo2", "--env", "QuadrotorSARL-v0", cwd=tmp_path, check=False)
    assert unknown.returncode == 2 and "unknown algorithm 'ppo2'" in unknown.stderr
    override = run("train.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "-params", "lambda_q:0.1", cwd=tmp_path, check=False)
    assert override.returncode == 2 and "lambda_q" in override.stderr
    bad_value = run("train.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "-n", "many", cwd=tmp_path, check=False)
    assert bad_value.returncode == 2 and "invalid int value" in bad_value.stderr
    env_kwarg = run("train.py", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "-n", "50", "--env-kwargs", "k_typo:1.0", cwd=tmp_path, check=False)
    assert env_kwarg.returncode != 0 and "k_typo" in env_kwarg.stderr
    assert not list((tmp_path / "logs").glob("*/*_1"))  # the half-made run was removed


def test_optimize_runs_trials(tmp_path):
    proc = run(
        "train.py", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "-n", "200", "-params", "learning_starts:100", "--optimize",
        "--n-trials", "2", "--n-startup-trials", "1", "--n-evaluations", "1", "--eval-episodes", "1", "--seed", "0", "--no-optim-plots",
        cwd=tmp_path,
    )
    assert re.search(r"Number of finished trials:\s+2", proc.stdout)
    assert list((tmp_path / "logs" / "matd3").glob("report_*.csv"))
