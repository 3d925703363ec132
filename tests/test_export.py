"""Export round trip: exported actors fed by the standalone observation builder act as
``model.predict`` on the env's observations; the builder needs numpy alone; clear refusals."""

from __future__ import annotations

import ast
import importlib.util
import json
import re
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3 import TD3

import sb3_quadmarl  # noqa: F401  (registers the envs)
from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.deploy import load_export, onnx_available
from sb3_quadmarl.envs.observation_builder import ObservationConfig
from sb3_quadmarl.export import main as export_main

FORMATS = ["torchscript"] + (["onnx"] if onnx_available() and importlib.util.find_spec("onnxruntime") else [])
README = Path(__file__).resolve().parent.parent / "README.md"
# what a vehicle's computer lacks: importing any of these from the builder or the script fails
BLOCKED = ["gymnasium", "stable_baselines3", "sb3_quadmarl", "numba", "scipy", "rl_zoo3"]
GOAL = {"x": np.array([0.3, -0.2, 0.1]), "b1": np.array([np.cos(2.0), np.sin(2.0), 0.4])}  # b1d off the horizontal


def _train(cls, env_id: str, **kwargs):
    th.set_num_threads(1)
    return cls("MlpPolicy", gym.make(env_id), learning_starts=100, batch_size=64, seed=0, **kwargs).learn(300)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> dict[str, tuple]:
    """A briefly trained CTDE MATD3 and a CAPS-TD3 (SARL) model, each saved and exported in
    every format installed here: name -> (model, env id, zip, {format: folder})."""
    root = tmp_path_factory.mktemp("export")
    specs = {
        "ctde": (MATD3, "QuadrotorMARL-v0", {"mode": "ctde", "policy_kwargs": {"critic_net_arch": [64, 64]}}),
        "sarl": (CAPSTD3, "QuadrotorSARL-v0", {"policy_kwargs": {"net_arch": {"pi": [16, 16], "qf": [64, 64]}}}),
    }
    out = {}
    for name, (cls, env_id, kwargs) in specs.items():
        model = _train(cls, env_id, **kwargs)
        path = root / f"{name}.zip"
        model.save(path)
        folders = {}
        for fmt in FORMATS:
            folders[fmt] = root / f"{name}_{fmt}"
            assert export_main([str(path), "--env", env_id, "--format", fmt, "-o", str(folders[fmt])]) == 0
        out[name] = (model, env_id, path, folders)
    return out


def _import_builder(folder: Path):
    """The copied observation_builder.py of an export, imported from its file."""
    spec = importlib.util.spec_from_file_location(f"observation_builder_{folder.name}", folder / "observation_builder.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _exported_action(manifest: dict, runners: dict, obs: dict[str, np.ndarray]) -> np.ndarray:
    return np.concatenate([runners[agent["name"]](obs[agent["name"]]) for agent in manifest["agents"]])


@pytest.mark.parametrize("physics", ["ode", "pybullet"])
@pytest.mark.parametrize("name", ["ctde", "sarl"])
def test_exported_actors_fed_by_the_builder_act_as_model_predict(trained, name, physics):
    """1000 steps flown by the model (episodes restart after a crash; a goal shift mid-way):
    at every step the builder, fed the sensed state, gives the env's observation and the
    exported actors give model.predict's action in physical units, in every format.
    PyBullet runs its default realistic preset: noisy, delayed sensing."""
    model, env_id, _, folders = trained[name]
    env = gym.make(env_id, physics=physics)
    unwrapped = env.unwrapped
    exports = {fmt: load_export(folder, threads=1) for fmt, folder in folders.items()}
    builder = _import_builder(folders["torchscript"]).ObservationBuilder.from_manifest(exports["torchscript"][0])

    def start(seed=None):
        obs, _ = env.reset(seed=seed, options={"goal": GOAL})
        s = unwrapped.sensed_state
        return obs, builder.reset(s.x, s.v, s.R, s.W, x_d=GOAL["x"], b1d=GOAL["b1"])

    obs, built = start(seed=3)
    episodes, shifted = 1, False
    for t in range(1000):
        np.testing.assert_allclose(builder.joint_observation(), obs, atol=1e-6, err_msg=f"observation, step {t}")
        action, _ = model.predict(obs, deterministic=True)
        want = unwrapped.action_to_physical(action)
        for fmt, (manifest, runners) in exports.items():
            np.testing.assert_allclose(_exported_action(manifest, runners, built), want, rtol=1e-5, atol=1e-5, err_msg=f"{fmt}, step {t}")
        obs, _, terminated, truncated, _ = env.step(action)
        s = unwrapped.sensed_state
        built = builder.step(s.x, s.v, s.R, s.W)
        assert builder.out_of_bounds() == terminated
        if terminated or truncated:
            obs, built = start()
            episodes += 1
        elif not shifted and t >= 300:  # tracking by goal shifting: the integrals carry over
            shifted = True
            obs = unwrapped.set_goal(x=[0.0, 0.1, -0.1], b1=[0.0, -1.0, 0.0])
            built = builder.set_goal(s.x, s.v, s.R, s.W, x_d=[0.0, 0.1, -0.1], b1d=[0.0, -1.0, 0.0])
    assert shifted or episodes > 1


def test_builder_runs_with_numpy_alone_and_matches_the_env(trained):
    """The copied builder, in a fresh interpreter where gymnasium, SB3, sb3_quadmarl and numba
    cannot be imported, gives the env's observation of an exact start."""
    folder = trained["ctde"][3]["torchscript"]
    yaw = np.deg2rad(150.0)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    state = {"x": [0.2, -0.1, 0.3], "v": [0.5, 0.0, -0.2], "R": R.tolist(), "W": [0.1, -0.3, 0.7]}
    code = f"""
import json, sys
for name in {BLOCKED!r}:
    sys.modules[name] = None
sys.path.insert(0, {str(folder)!r})
from observation_builder import ObservationBuilder
manifest = json.load(open({str(folder / 'manifest.json')!r}))
builder = ObservationBuilder.from_manifest(manifest)
s = json.loads(sys.argv[1])
obs = builder.reset(s["x"], s["v"], s["R"], s["W"], x_d={GOAL['x'].tolist()!r}, b1d={GOAL['b1'].tolist()!r})
print(json.dumps({{k: v.tolist() for k, v in obs.items()}}))
"""
    done = subprocess.run([sys.executable, "-c", code, json.dumps(state)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    built = json.loads(done.stdout)
    env = gym.make("QuadrotorMARL-v0")
    obs, _ = env.reset(options={"state": {k: np.array(v) for k, v in state.items()}, "goal": GOAL})
    np.testing.assert_allclose(np.concatenate([built["translation"], built["yaw"]]), obs, atol=1e-6)


def _readme_deploy_script() -> str:
    section = README.read_text().split("## Deploy", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the Deploy section has one Python script"
    return blocks[0]


@pytest.mark.parametrize("fmt", FORMATS)
def test_readme_deploy_script_runs_without_sb3(trained, tmp_path, fmt):
    """The README's script, with gymnasium, SB3 and sb3_quadmarl unimportable, prints the
    action model.predict takes in the same state."""
    model, _, _, folders = trained["ctde"]
    script = tmp_path / "deploy.py"
    script.write_text(f"import sys\nfor name in {BLOCKED!r}:\n    sys.modules[name] = None\n" + _readme_deploy_script())
    done = subprocess.run([sys.executable, str(script), str(folders[fmt])], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    printed = ast.literal_eval(done.stdout.strip().splitlines()[-1])
    yaw = np.deg2rad(30.0)  # the script's measured state
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    env = gym.make("QuadrotorMARL-v0")
    obs, _ = env.reset(options={"state": {"x": np.array([0.1, 0.0, 0.0]), "R": R}})
    want = env.unwrapped.action_to_physical(model.predict(obs, deterministic=True)[0])
    np.testing.assert_allclose(np.concatenate([printed["translation"], printed["yaw"]]), want, rtol=1e-5, atol=1e-5)


def test_manifest_describes_the_observation_the_actions_and_the_files(trained):
    _, env_id, path, folders = trained["ctde"]
    folder = folders["torchscript"]
    manifest = json.loads((folder / "manifest.json").read_text())
    env = gym.make(env_id).unwrapped
    assert manifest["task"] == "marl" and [a["name"] for a in manifest["agents"]] == ["translation", "yaw"]
    obs = manifest["observation"]
    assert (obs["alpha"], obs["dt"], obs["integrals"]["alpha"]) == (0.01, 0.005, 0.01)  # the paper's leak [1/s] and 200 Hz
    assert (obs["x_lim"], obs["v_lim"], obs["W_lim"], obs["I_lim"]) == (1.0, 2.0, 2.0 * np.pi, 10.0)  # the paper's scales
    assert ObservationConfig.from_dict(obs) == ObservationConfig("marl", 0.01, 0.005)  # what the builder reads back
    translation, yaw = manifest["agents"]
    assert [f[0] for f in translation["observation"]["fields"]] == ["e_x", "e_Ix", "e_v", "b3", "e_w12"]
    assert [f[0] for f in yaw["observation"]["fields"]] == ["b1", "e_W3", "e_b1", "e_Ib1"]
    assert yaw["observation"]["joint_slice"] == [15, 21] and yaw["action"]["joint_slice"] == [4, 5]
    for agent in manifest["agents"]:  # the action map is the env's
        sl = slice(*agent["action"]["joint_slice"])
        a = np.linspace(-1.0, 1.0, 5)
        np.testing.assert_allclose(np.array(agent["action"]["offset"]) + np.array(agent["action"]["scale"]) * a[sl], env.action_to_physical(a)[sl])
    assert [c["unit"] for c in translation["action"]["components"]] == ["N", "N m", "N m", "N m"]
    assert manifest["model_config"]["algo"] == "matd3" and manifest["model_config"]["mode"] == "ctde"
    assert manifest["model_config"]["agent_names"] == ["translation", "yaw"]
    assert translation["network"]["hidden"] == [16, 16] and yaw["network"]["hidden"] == [8, 8]
    assert manifest["code_version"]["sb3_quadmarl"] == sb3_quadmarl.__version__
    import hashlib

    assert hashlib.sha256((folder / "yaw.pt").read_bytes()).hexdigest() == yaw["sha256"]
    assert hashlib.sha256((folder / "observation_builder.py").read_bytes()).hexdigest() == obs["builder"]["sha256"]


def _zoo_yaml(path: Path, data: dict) -> None:
    path.write_text(yaml.dump(OrderedDict(data)))  # rl_zoo3's format: an OrderedDict dump


def test_a_zoo_run_folder_exports_with_its_saved_env_settings(trained, tmp_path, capsys):
    model, env_id, _, _ = trained["ctde"]
    run = tmp_path / "matd3" / f"{env_id}_1"
    (run / env_id).mkdir(parents=True)
    model.save(run / f"{env_id}.zip")
    _zoo_yaml(run / env_id / "args.yml", {"algo": "matd3", "env": env_id, "seed": 0})
    _zoo_yaml(run / env_id / "config.yml", {"env_kwargs": {"domain_randomization": True}, "gamma": 0.99})
    assert export_main([str(run), "-o", str(tmp_path / "out")]) == 0
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["source"]["env_id"] == env_id and manifest["model_config"]["hyperparams"]["gamma"] == 0.99
    assert manifest["observation"]["alpha"] == 0.01
    # the run's env options are the ones exported: its integrals' leak reaches the builder's settings
    _zoo_yaml(run / env_id / "config.yml", {"env_kwargs": {"alpha": 1.0}})
    assert export_main([str(run / f"{env_id}.zip"), "-o", str(tmp_path / "out2")]) == 0
    manifest = json.loads((tmp_path / "out2" / "manifest.json").read_text())
    assert manifest["observation"]["alpha"] == 1.0 and manifest["env_config"]["resolved"]["alpha"] == 1.0


def test_export_refuses_an_env_without_agent_spec(tmp_path, capsys):
    model = TD3("MlpPolicy", "Pendulum-v1", learning_starts=10**6, seed=0)  # no training needed
    model.save(tmp_path / "pendulum.zip")
    out = tmp_path / "out"
    assert export_main([str(tmp_path / "pendulum.zip"), "--env", "Pendulum-v1", "-o", str(out)]) == 2
    assert "no agent spec" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob(".out.partial-*"))


def test_export_refuses_an_existing_output_path_and_leaves_it_alone(trained, tmp_path, capsys):
    _, env_id, path, _ = trained["sarl"]
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert export_main([str(path), "--env", env_id, "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err and [p.name for p in out.iterdir()] == ["keep.txt"]


def test_export_of_a_bare_zip_needs_the_env(trained, tmp_path, capsys):
    assert export_main([str(trained["sarl"][2]), "-o", str(tmp_path / "out")]) == 2
    assert "--env" in capsys.readouterr().err and not (tmp_path / "out").exists()
