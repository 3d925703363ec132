"""evaluate.py --export: an export folder flies the protocol as the model it was made from, in both
physics, with the env and env options of its manifest; a folder that is no export is refused in one line."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import gymnasium as gym
import pytest
import torch as th

from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.deploy import onnx_available
from sb3_quadmarl.export import main as export_main

ROOT = Path(__file__).resolve().parent.parent
FORMATS = ["torchscript"] + (["onnx"] if onnx_available() and importlib.util.find_spec("onnxruntime") else [])
PROTOCOL = ["--n-starts", "3", "--duration", "0.5", "--yaw0", "30", "150"]
# steps of the thrusts: a float32 thrust (~5 N, rounding 5e-7 N) against a mean step |dT| of ~0.01 N
THRUST_METRICS, THRUST_RTOL = ("smoothness", "thrust_rate_N"), 1e-5


def _evaluate_module():
    spec = importlib.util.spec_from_file_location("evaluate_script", ROOT / "evaluate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


evaluate = _evaluate_module()


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> dict[str, tuple]:
    """A briefly trained CTDE MATD3 and a CAPS-TD3 trained at 100 Hz (dt = 0.01, an env option its
    export's manifest keeps), saved and exported in every installed format:
    name -> (algo, env id, the options it was trained with, zip, {format: folder})."""
    th.set_num_threads(1)
    root = tmp_path_factory.mktemp("evaluate_export")
    specs = {
        "ctde": ("matd3", MATD3, "QuadrotorMARL-v0", {}, {"mode": "ctde", "policy_kwargs": {"critic_net_arch": [32, 32]}}),
        "sarl": ("caps_td3", CAPSTD3, "QuadrotorSARL-v0", {"dt": 0.01}, {"policy_kwargs": {"net_arch": {"pi": [16, 16], "qf": [32, 32]}}}),
    }
    out = {}
    for name, (algo, cls, env_id, env_kwargs, kwargs) in specs.items():
        model = cls("MlpPolicy", gym.make(env_id, **env_kwargs), learning_starts=100, batch_size=64, seed=0, **kwargs).learn(300)
        path = root / f"{name}.zip"
        model.save(path)
        folders = {fmt: root / f"{name}_{fmt}" for fmt in FORMATS}
        options = [f"{k}:{v}" for k, v in env_kwargs.items()]
        for fmt, folder in folders.items():
            assert export_main([str(path), "--env", env_id, "--format", fmt, "-o", str(folder), *(["--env-kwargs", *options] if options else [])]) == 0
        out[name] = (algo, env_id, options, path, folders)
    return out


def _rows(argv: list[str], out: Path, capsys) -> tuple[dict, str]:
    assert evaluate.main([*argv, *PROTOCOL, "--json", str(out)]) == 0, capsys.readouterr().err
    return json.loads(out.read_text()), capsys.readouterr().out


@pytest.mark.parametrize("physics", ["ode", "pybullet"])
@pytest.mark.parametrize("name", ["ctde", "sarl"])
def test_an_export_scores_as_the_model_it_was_made_from(exported, name, physics, tmp_path, capsys):
    """Same starts, same noise: every number of every row agrees to float32 round-off; the export's
    env and env options (the SARL model's 100 Hz) come from its manifest, with no --env."""
    algo, env_id, options, path, folders = exported[name]
    physics_flags = ["--physics", physics]
    model, _ = _rows(["--model", str(path), "--algo", algo, "--env", env_id, *physics_flags, *(["--env-kwargs", *options] if options else [])],
                     tmp_path / "model.json", capsys)
    for fmt, folder in folders.items():
        record, table = _rows(["--export", str(folder), *physics_flags], tmp_path / f"{fmt}.json", capsys)
        assert f"| {algo} {fmt} export ({env_id}, {model['physics']}) |" in table
        assert record["env"] == env_id and record["model"] == str(folder) and record["physics"] == model["physics"]
        assert len(record["rows"]) == len(model["rows"]) == 2
        for got, want in zip(record["rows"], model["rows"]):
            assert got.keys() == want.keys() and got["crashes"] == want["crashes"] and got["n_starts"] == 3
            for key, value in want.items():
                assert got[key] == pytest.approx(value, rel=THRUST_RTOL if key in THRUST_METRICS else 1e-6), f"{fmt} {key}"
    if options:  # without its options the model flies otherwise: the export did not fly the defaults
        default, _ = _rows(["--model", str(path), "--algo", algo, "--env", env_id, *physics_flags], tmp_path / "default.json", capsys)
        assert default["rows"][0]["ex_cm"] != pytest.approx(model["rows"][0]["ex_cm"], rel=1e-3)


def test_evaluate_refuses_what_is_no_export_in_one_line(exported, tmp_path, capsys):
    _, env_id, _, path, folders = exported["ctde"]
    folder = folders[FORMATS[0]]
    for bad, message in ((tmp_path, "is not an export folder: it has no manifest.json"), (path, "is not a folder"),
                         (tmp_path / "nowhere", "does not exist")):
        assert evaluate.main(["--export", str(bad), *PROTOCOL]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    (tmp_path / "manifest.json").write_text("{not json")
    assert evaluate.main(["--export", str(tmp_path)]) == 2
    assert "is not an export manifest" in capsys.readouterr().err
    broken = tmp_path / "broken"
    shutil.copytree(folder, broken)
    next(broken.glob("translation.*")).write_bytes(b"not a network")
    assert evaluate.main(["--export", str(broken)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot load" in err and "translation." in err, err
    assert evaluate.main(["--export", str(folder), "--env", "QuadrotorSARL-v0"]) == 2
    assert f"contradicts export {folder}, made for {env_id}" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        evaluate.parse_args(["--export", str(folder), "--algo", "matd3"])
    assert "leave out --baseline, --algo and --model" in capsys.readouterr().err
