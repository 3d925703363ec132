"""End-to-end, in subprocesses: the zoo's enjoy, record_video and plot scripts on a run that
``python train.py`` made (a few hundred steps), and evaluate.py's goal pose and model checks."""

import importlib.util
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import matplotlib.image as mpimg
import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.slow  # trains models or runs the CLIs end to end

ROOT = Path(__file__).resolve().parent.parent
RUN = Path("logs") / "matd3" / "QuadrotorMARL-v0_1"


def run(*args: str, cwd: Path, check: bool = True, env: dict | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=600, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"{args} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture(scope="module")
def quickstart(tmp_path_factory) -> Path:
    """``python train.py`` with a few flags: the quickstart fills in the rest (CTDE, seed 0, TensorBoard
    in runs/); a second seed, as the zoo's plot_from_file compares runs (it fails on a single one)."""
    cwd = tmp_path_factory.mktemp("quickstart")
    tiny = ["-n", "200", "--eval-freq", "100", "--eval-episodes", "2", "-params", "learning_starts:100"]  # all_plots averages episodes
    run(str(ROOT / "train.py"), *tiny, cwd=cwd)
    run(str(ROOT / "train.py"), *tiny, "--seed", "1", cwd=cwd)
    return cwd


def test_train_fills_in_the_quickstart_around_the_given_flags(quickstart):
    assert (quickstart / RUN / "QuadrotorMARL-v0.zip").exists() and (quickstart / RUN / "evaluations.npz").exists()
    args = yaml.load((quickstart / RUN / "QuadrotorMARL-v0" / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
    assert args["n_timesteps"] == 200 and args["seed"] == 0 and args["num_threads"] == 1 and args["tensorboard_log"] == "runs"
    assert (quickstart / "runs" / "QuadrotorMARL-v0").is_dir()


def test_enjoy_flies_the_model_and_skips_the_window_without_a_display(quickstart):
    headless = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = run("-m", "sb3_quadmarl.enjoy", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "--exp-id", "1", "-n", "400", cwd=quickstart, env=headless)
    assert f"Loading {RUN / 'QuadrotorMARL-v0.zip'}" in proc.stdout  # -f logs filled in; SGDR loads with a zero rate
    assert "adding --no-render" in proc.stderr


def test_record_video_writes_a_real_time_clip_of_the_vehicle(quickstart):
    run("-m", "sb3_quadmarl.record_video", "--algo", "matd3", "--env", "QuadrotorMARL-v0", "-n", "60", "-o", "videos", cwd=quickstart)  # the latest run
    videos = list((quickstart / "videos").glob("*.mp4"))
    assert len(videos) == 1
    reader = imageio.get_reader(videos[0], format="ffmpeg")
    frames = np.array([frame for frame in reader.iter_data()])  # (not list(reader): its length is inf)
    assert reader.get_meta_data()["fps"] == pytest.approx(200)
    assert len(frames) >= 55 and frames.shape[1:] == (400, 400, 3)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 100  # the vehicle moved


def test_zoo_plot_scripts_read_the_run(quickstart):
    agg = {**os.environ, "MPLBACKEND": "Agg"}
    train_plot = run("-m", "rl_zoo3.plots.plot_train", "-a", "matd3", "-e", "QuadrotorMARL-v0", "-f", "logs", "-w", "1", cwd=quickstart, env=agg)
    assert "No data available" not in train_plot.stdout
    run("-m", "rl_zoo3.plots.all_plots", "-a", "matd3", "-e", "QuadrotorMARL-v0", "-f", "logs", "--no-display", "-o", "results",
        cwd=quickstart, env=agg)
    results = pickle.loads((quickstart / "results.pkl").read_bytes())
    assert len(results["QuadrotorMARL-v0"]["MATD3-logs"]["last_evals"]) == 2  # both seeds read
    run("-m", "rl_zoo3.plots.plot_from_file", "-i", "results.pkl", "-o", "curves.png", "--format", "png", "--no-million", cwd=quickstart, env=agg)
    assert mpimg.imread(quickstart / "curves.png").std() > 0.05


def _evaluate_module():
    spec = importlib.util.spec_from_file_location("evaluate_script", ROOT / "evaluate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_evaluate_names_the_algorithm_a_model_was_saved_by(quickstart, capsys):
    evaluate = _evaluate_module()
    model = str(quickstart / RUN / "QuadrotorMARL-v0.zip")
    assert evaluate.main(["--model", model, "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "--n-starts", "1"]) == 2
    assert "saved by matd3" in capsys.readouterr().err
    assert evaluate.main(["--model", model, "--algo", "matd3", "--env", "QuadrotorSARL-v0", "--n-starts", "1"]) == 2
    assert "observation_space" in capsys.readouterr().err


def test_evaluate_moves_and_turns_the_protocol(quickstart, tmp_path, capsys):
    evaluate = _evaluate_module()
    common = ["--algo", "matd3", "--env", "QuadrotorMARL-v0", "-f", str(quickstart / "logs"), "--n-starts", "2", "--duration", "0.3"]
    assert evaluate.main([*common, "--json", str(tmp_path / "here.json")]) == 0
    table = capsys.readouterr().out
    assert "| matd3 (QuadrotorMARL-v0, ode) |" in table and ".zip" not in table  # the method, not a path
    assert evaluate.main([*common, "--goal-x", "1.5", "-2", "-0.5", "--goal-heading-deg", "120", "--json", str(tmp_path / "there.json")]) == 0
    here, there = (json.loads((tmp_path / f).read_text()) for f in ("here.json", "there.json"))
    assert there["goal_x"] == [1.5, -2.0, -0.5] and there["goal_heading_deg"] == 120.0
    for a, b in zip(here["rows"], there["rows"]):
        assert b["ex_cm"] == pytest.approx(a["ex_cm"], rel=1e-4) and b["eb1_deg"] == pytest.approx(a["eb1_deg"], rel=1e-4, abs=1e-3)
