"""Trained agents: actor-only saves (small, loaded by the algorithms' own ``load`` and the zoo's tools,
acting as the full model, refusing to train), ``ship`` on train.py and reproduce.py runs, ``recompute``
against the recorded numbers, and the repo's own trained_agents/ flown again."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_quadmarl  # noqa: F401  (registers the envs)
from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.common.actor_only import SavedWithoutCritics, saved_actor_only
from sb3_quadmarl.common.zoo_files import read_zoo_yaml
from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol
from sb3_quadmarl.trained_agents import MANIFEST, TOLERANCE, ShipError, entries, recompute_entry

ROOT = Path(__file__).resolve().parent.parent
# train.py at a tiny budget, on the recommended recipes (their equivariant yaw actor and 128-wide critics)
TINY = ["-n", "300", "--eval-freq", "-1", "--seed", "0", "--threads", "1", "-params", "learning_starts:100", "buffer_size:1000"]
RUNS = {"matd3": ("QuadrotorMARL-v0", "matd3_recommended.yml", ["--n-starts", "3", "--physics", "ode", "pybullet"]),
        "caps_td3": ("QuadrotorSARL-v0", "caps_td3_recommended.yml", ["--n-starts", "3", "--physics", "ode"])}
REFUSAL = "saved without critics"


def run(*args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"{args} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


def ship(*args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    return run("-m", "sb3_quadmarl.trained_agents", "ship", *args, cwd=cwd, check=check)


def recompute(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return run("-m", "sb3_quadmarl.trained_agents", "recompute", *args, cwd=cwd, check=False)


def observations(space: gym.spaces.Box, n: int = 256) -> np.ndarray:
    space.seed(1)
    return np.stack([space.sample() for _ in range(n)])


# --- actor-only saves, in process --------------------------------------------------------------

@pytest.fixture(scope="module")
def models() -> dict[str, tuple]:
    """A briefly trained MATD3 (CTDE, equivariant yaw actor) and CAPS-TD3, with the recommended recipes' 128-wide critics."""
    th.set_num_threads(1)
    common = {"learning_starts": 100, "batch_size": 64, "buffer_size": 1000, "seed": 0}
    return {
        "matd3": (MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), equivariant_actor=[False, True],
                        policy_kwargs={"critic_net_arch": [128, 128]}, **common).learn(200), "QuadrotorMARL-v0"),
        "caps_td3": (CAPSTD3("MlpPolicy", gym.make("QuadrotorSARL-v0"),
                             policy_kwargs={"net_arch": {"pi": [16, 16], "qf": [128, 128]}}, **common).learn(200), "QuadrotorSARL-v0"),
    }


@pytest.mark.parametrize("algo", ["matd3", "caps_td3"])
def test_an_actor_only_save_is_small_and_acts_as_the_full_model(models, algo, tmp_path):
    model, env_id = models[algo]
    model.save(tmp_path / "full.zip")
    model.save(tmp_path / "small.zip", actor_only=True)
    assert not model.actor_only  # the mark lasts the save only
    full_bytes, small_bytes = (tmp_path / "full.zip").stat().st_size, (tmp_path / "small.zip").stat().st_size
    assert full_bytes >= 10 * small_bytes, (full_bytes, small_bytes)
    with zipfile.ZipFile(tmp_path / "small.zip") as archive:
        members = set(archive.namelist())
    assert "actor.pth" in members and not members & {"policy.pth", "actor.optimizer.pth", "critic.optimizer.pth"}
    assert saved_actor_only(tmp_path / "small.zip") and not saved_actor_only(tmp_path / "full.zip")
    obs = observations(model.observation_space)
    expected = model.predict(obs, deterministic=True)[0]
    cls = type(model)
    loaded = cls.load(tmp_path / "small.zip")
    assert loaded.actor_only and np.array_equal(loaded.predict(obs, deterministic=True)[0], expected)  # bit for bit
    # as rl_zoo3's enjoy and record_video load it: a zero rate, a one-sample buffer, the env
    zoo_loaded = cls.load(tmp_path / "small.zip", env=gym.make(env_id), custom_objects={"learning_rate": 0.0}, buffer_size=1)
    assert np.array_equal(zoo_loaded.predict(obs, deterministic=True)[0], expected)


def test_an_actor_only_model_refuses_to_train_and_to_pass_for_a_full_save(models, tmp_path):
    model, env_id = models["matd3"]
    model.save(tmp_path / "small.zip", actor_only=True)
    loaded = MATD3.load(tmp_path / "small.zip", env=gym.make(env_id), learning_starts=0)
    before = [p.detach().clone() for p in loaded.policy.parameters()]
    for call in (lambda: loaded.learn(50), lambda: loaded.train(1, 16)):
        with pytest.raises(SavedWithoutCritics) as err:
            call()
        message = str(err.value)
        assert REFUSAL in message and "train from a full save or a checkpoint" in message and "\n" not in message
    assert loaded.num_timesteps == model.num_timesteps and all(th.equal(a, b) for a, b in zip(before, loaded.policy.parameters()))
    with pytest.raises(SavedWithoutCritics, match="a full save needs them"):
        loaded.save(tmp_path / "full.zip", actor_only=False)
    assert not (tmp_path / "full.zip").exists()
    loaded.save(tmp_path / "again.zip")  # as it is: actor-only again
    assert saved_actor_only(tmp_path / "again.zip") and MATD3.load(tmp_path / "again.zip").actor_only


def test_a_full_save_stays_the_full_save_and_trains_on(models, tmp_path):
    model, env_id = models["caps_td3"]
    model.save(tmp_path / "full.zip")
    with zipfile.ZipFile(tmp_path / "full.zip") as archive:
        assert {"policy.pth", "actor.optimizer.pth", "critic.optimizer.pth"} <= set(archive.namelist())
    loaded = CAPSTD3.load(tmp_path / "full.zip", env=gym.make(env_id))
    assert not loaded.actor_only
    loaded.learn(20, reset_num_timesteps=False)
    assert loaded.num_timesteps == model.num_timesteps + 20


# --- the protocol's per-start values ------------------------------------------------------------

def test_the_protocol_keeps_each_start_and_its_first_starts_fly_as_in_the_whole_protocol():
    env = gym.make("QuadrotorMARL-v0")
    whole = run_protocol(GeometricController(env), "marl", ProtocolConfig(n_starts=20, duration_s=2.0), per_start=True)
    first = run_protocol(GeometricController(env), "marl", ProtocolConfig(n_starts=5, duration_s=2.0), per_start=True)
    for row, part in zip(whole, first):
        starts = row.per_start
        assert len(starts["ex_cm"]) == 20 and sum(starts["crashed"]) == row.crashes
        assert np.dot(starts["ex_cm"], starts["steps"]) / sum(starts["steps"]) == pytest.approx(row.ex_cm, rel=1e-12)  # the row's mean
        for key in ("ex_cm", "eb1_deg", "ex_final_cm"):
            assert np.allclose(starts[key][:5], part.per_start[key], rtol=0, atol=TOLERANCE)
    assert "per_start" not in run_protocol(GeometricController(env), "marl", ProtocolConfig(n_starts=2, duration_s=0.1))[0].to_dict()


def test_pybullet_protocol_repeats_bit_for_bit_when_starts_crash():
    """A crashed start restarts at random and draws sensor noise from the stream every start shares:
    seeded restarts make the whole protocol repeat."""
    untrained = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), seed=3, policy_kwargs={"critic_net_arch": [8]})
    kwargs = {"physics": "pybullet", "physics_kwargs": {"preset": "realistic", "seed": 0}}
    first, again = (run_protocol(untrained, "marl", ProtocolConfig(n_starts=3), env_kwargs=kwargs, per_start=True) for _ in range(2))
    assert sum(r.crashes for r in first) > 0  # the case that used to differ
    assert [r.to_dict() for r in first] == [r.to_dict() for r in again]


# --- ship and recompute, end to end -------------------------------------------------------------

@pytest.fixture(scope="module")
def shipped(tmp_path_factory) -> Path:
    """A tiny MATD3 and CAPS-TD3 run of train.py, shipped into ``<cwd>/trained_agents`` (the MATD3 one on both physics)."""
    cwd = tmp_path_factory.mktemp("shipped")
    for algo, (env_id, conf, protocol) in RUNS.items():
        run(str(ROOT / "train.py"), "--algo", algo, "--env", env_id, "--conf-file", str(ROOT / "zoo_configs" / conf), *TINY, cwd=cwd)
        ship(f"logs/{algo}/{env_id}_1", "trained_agents", "--algo", algo, *protocol, cwd=cwd)
    return cwd


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["matd3", "caps_td3"])
def test_ship_writes_the_zoo_layout_a_small_model_and_its_manifest(shipped, algo):
    env_id, conf, _ = RUNS[algo]
    run_dir, entry = shipped / "logs" / algo / f"{env_id}_1", shipped / "trained_agents" / algo / f"{env_id}_1"
    assert sorted(p.relative_to(entry).as_posix() for p in entry.rglob("*") if p.is_file()) == \
        sorted([f"{env_id}.zip", f"{env_id}/args.yml", f"{env_id}/config.yml", MANIFEST])
    for name in ("args.yml", "config.yml"):  # train.py's own files
        assert (entry / env_id / name).read_bytes() == (run_dir / env_id / name).read_bytes()
    full, small = run_dir / f"{env_id}.zip", entry / f"{env_id}.zip"
    assert full.stat().st_size >= 10 * small.stat().st_size
    cls = MATD3 if algo == "matd3" else CAPSTD3
    model, shipped_model = cls.load(full), cls.load(small)
    obs = observations(model.observation_space)
    assert np.array_equal(shipped_model.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    manifest = json.loads((entry / MANIFEST).read_text())
    assert manifest["recipe"] == {"conf_file": f"zoo_configs/{conf}", "hyperparams": {"learning_starts": 100, "buffer_size": 1000}}
    assert (manifest["seed"], manifest["train_steps"], manifest["model"]["num_timesteps"]) == (0, 300, 300)
    assert manifest["model"]["actor_only"] and manifest["model"]["bytes"] == small.stat().st_size
    assert manifest["code"]["shipped_by"] and manifest["protocol"]["recorded_by"] == "ship"
    rows = manifest["protocol"]["rows"]
    assert sorted(rows) == sorted(manifest["protocol"]["evaluation"]["physics"])
    assert all(len(r["per_start"]["ex_cm"]) == 3 and r["n_starts"] == 3 for per_psi in rows.values() for r in per_psi)


@pytest.mark.slow
def test_the_zoo_tools_fly_a_shipped_agent(shipped):
    common = ["--algo", "matd3", "--env", "QuadrotorMARL-v0"]
    run(str(ROOT / "evaluate.py"), *common, "-f", "trained_agents", "--exp-id", "1", "--n-starts", "2", "--json", "ev.json", cwd=shipped)
    manifest = json.loads((shipped / "trained_agents/matd3/QuadrotorMARL-v0_1" / MANIFEST).read_text())
    for row, recorded in zip(json.loads((shipped / "ev.json").read_text())["rows"], manifest["protocol"]["rows"]["ode"]):
        assert row["ex_cm"] == pytest.approx(np.dot(recorded["per_start"]["ex_cm"][:2], recorded["per_start"]["steps"][:2])
                                             / sum(recorded["per_start"]["steps"][:2]), abs=TOLERANCE)  # the manifest's first 2 starts
    run("-m", "sb3_quadmarl.export", "trained_agents/matd3/QuadrotorMARL-v0_1", "-o", "deploy", cwd=shipped)
    assert json.loads((shipped / "deploy" / "manifest.json").read_text())["source"]["algo"] == "matd3"
    enjoy = run("-m", "sb3_quadmarl.enjoy", *common, "-f", "trained_agents", "--exp-id", "1", "--no-render", "-n", "50", cwd=shipped)
    assert "Loading trained_agents/matd3/QuadrotorMARL-v0_1/QuadrotorMARL-v0.zip" in enjoy.stdout
    run("-m", "sb3_quadmarl.record_video", *common, "-f", "trained_agents", "--exp-id", "1", "-n", "20", "-o", "videos", cwd=shipped)
    assert len(list((shipped / "videos").glob("*.mp4"))) == 1
    warm = run(str(ROOT / "train.py"), *common, "-n", "200", "-i", "trained_agents/matd3/QuadrotorMARL-v0_1/QuadrotorMARL-v0.zip",
               cwd=shipped, check=False)
    assert warm.returncode == 2 and REFUSAL in warm.stderr and not (shipped / "logs/matd3/QuadrotorMARL-v0_2").exists()


@pytest.mark.slow
def test_recompute_matches_and_reports_a_tampered_number(shipped, tmp_path):
    whole = recompute("trained_agents", cwd=shipped)
    assert whole.returncode == 0 and whole.stdout.count("match (every value within") == 2, whole.stdout + whole.stderr
    assert "| pybullet | 150 |" in whole.stdout  # the MATD3 agent's both physics, crashes and all
    assert recompute("trained_agents", "--n-starts", "2", cwd=shipped).returncode == 0
    with pytest.raises(ShipError, match="share one sensor-noise stream"):
        recompute_entry(shipped / "trained_agents" / "matd3" / "QuadrotorMARL-v0_1", n_starts=2, physics=["pybullet"])
    tampered = tmp_path / "trained_agents"
    shutil.copytree(shipped / "trained_agents", tampered)
    path = tampered / "caps_td3" / "QuadrotorSARL-v0_1" / MANIFEST
    manifest = json.loads(path.read_text())
    manifest["protocol"]["rows"]["ode"][1]["ex_cm"] += 0.01
    manifest["protocol"]["rows"]["ode"][0]["per_start"]["eb1_deg"][1] += 0.01
    path.write_text(json.dumps(manifest))
    report = recompute(str(tampered), cwd=shipped)
    assert report.returncode == 1 and "MISMATCH ode psi0 150: ex_cm" in report.stdout
    partial = recompute(str(tampered), "--n-starts", "2", cwd=shipped)
    assert partial.returncode == 1 and "MISMATCH ode psi0 30 start 1: eb1_deg" in partial.stdout
    assert recompute(str(tampered), "--n-starts", "4", cwd=shipped).returncode == 2  # more than were recorded


@pytest.mark.slow
def test_shipping_never_overwrites_and_refuses_an_unfinished_run(shipped, tmp_path):
    entry = shipped / "trained_agents" / "caps_td3" / "QuadrotorSARL-v0_1"
    before = {p: p.read_bytes() for p in entry.rglob("*") if p.is_file()}
    again = ship("logs/caps_td3/QuadrotorSARL-v0_1", "trained_agents", "--id", "1", "--n-starts", "2", "--physics", "ode", cwd=shipped, check=False)
    assert again.returncode == 2 and "exists; shipping never overwrites" in again.stderr
    assert {p: p.read_bytes() for p in entry.rglob("*") if p.is_file()} == before
    ship("logs/caps_td3/QuadrotorSARL-v0_1", "trained_agents", "--full", "--n-starts", "2", "--physics", "ode", cwd=shipped)  # the next free id
    second = shipped / "trained_agents" / "caps_td3" / "QuadrotorSARL-v0_2"
    assert (second / "QuadrotorSARL-v0.zip").read_bytes() == (shipped / "logs/caps_td3/QuadrotorSARL-v0_1/QuadrotorSARL-v0.zip").read_bytes()
    assert not json.loads((second / MANIFEST).read_text())["model"]["actor_only"] and not CAPSTD3.load(second / "QuadrotorSARL-v0.zip").actor_only
    shutil.rmtree(second)  # the other tests see one agent per algorithm
    unfinished = tmp_path / "unfinished"
    shutil.copytree(shipped / "logs" / "caps_td3" / "QuadrotorSARL-v0_1", unfinished)
    (unfinished / "QuadrotorSARL-v0.zip").unlink()
    for folder, message in ((unfinished, "holds no finished model: no QuadrotorSARL-v0.zip"), (tmp_path, "is not a zoo run folder"),
                            (tmp_path / "nowhere", "is not a folder")):
        proc = ship(str(folder), str(tmp_path / "out"), cwd=shipped, check=False)
        assert proc.returncode == 2 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_reproduce_run_ships_with_the_numbers_its_result_recorded(tmp_path):
    from sb3_quadmarl.experiments.plan import load_plan
    from sb3_quadmarl.experiments.runs import RESULT, run_job

    plan = load_plan("quick", methods=["sarl"], seeds=[0], n_timesteps=300, hyperparams={"learning_starts": 100, "mixed_precision": False},
                     evaluation={"eval_freq": 1000, "checkpoint_freq": 200, "protocol_starts": 3, "n_eval_episodes": 1, "physics": ["ode"]})
    result = run_job(plan.runs[0], tmp_path / "runs", plan.evaluation, threads=1)
    run_dir = tmp_path / "runs" / "sarl_seed0"
    ship(str(run_dir), "trained_agents", cwd=tmp_path)
    entry = tmp_path / "trained_agents" / "caps_td3" / "QuadrotorSARL-v0_1"
    manifest = json.loads((entry / MANIFEST).read_text())
    assert manifest["protocol"]["recorded_by"] == RESULT
    assert [{k: v for k, v in r.items() if k != "per_start"} for r in manifest["protocol"]["rows"]["ode"]] == result["protocol"]["final"]["ode"]
    assert manifest["code"]["trained_by"] == result["trained_by"] and manifest["code"]["evaluated_by"] == result["code"]
    assert manifest["recipe"]["method"] == "sarl" and manifest["seed"] == 0 and manifest["train_steps"] == 300
    args = read_zoo_yaml(entry / "QuadrotorSARL-v0" / "args.yml")
    assert "env_kwargs" in args and args["env_kwargs"] is None  # the key the zoo's enjoy reads, as it writes it
    assert {k: v for k, v in args.items() if k != "env_kwargs"} == read_zoo_yaml(run_dir / "QuadrotorSARL-v0" / "args.yml")
    run("-m", "sb3_quadmarl.enjoy", "--algo", "caps_td3", "--env", "QuadrotorSARL-v0", "-f", "trained_agents", "--no-render", "-n", "30", cwd=tmp_path)
    assert recompute("trained_agents", cwd=tmp_path).returncode == 0

    drifted = tmp_path / "drifted"
    shutil.copytree(run_dir, drifted)
    record = json.loads((drifted / RESULT).read_text())
    record["protocol"]["final"]["ode"][0]["eb1_deg"] += 0.01
    (drifted / RESULT).write_text(json.dumps(record))
    proc = ship(str(drifted), str(tmp_path / "out"), cwd=tmp_path, check=False)
    assert proc.returncode == 2 and "does not fly the numbers" in proc.stderr and not (tmp_path / "out").exists()
    stopped = replace(plan.runs[0], seed=1)
    assert run_job(stopped, tmp_path / "runs", plan.evaluation, threads=1, stop_at_step=200) is None  # checkpointed mid-run
    proc = ship(str(tmp_path / "runs" / "sarl_seed1"), str(tmp_path / "out"), cwd=tmp_path, check=False)
    assert proc.returncode == 2 and "holds no finished model" in proc.stderr


def test_the_repos_trained_agents_fly_their_recorded_numbers():
    """Every agent in the repo's trained_agents/, its first 2 starts of each psi0 in the ODE, start by
    start against the values recorded when it was shipped: shipped numbers and agents cannot drift apart."""
    found = entries(ROOT / "trained_agents")
    if not found:
        pytest.skip("the repo's trained_agents/ holds no agent yet (python -m sb3_quadmarl.trained_agents ship adds one)")
    reports = [recompute_entry(entry, n_starts=2) for entry in found]
    assert all(ok for ok, _ in reports), "\n".join(report for ok, report in reports if not ok)
