"""The benchmark scripts users rerun: each run as users run it (a subprocess, on a tiny budget), and
released_actor.py's argument errors and adapter (its observation and action maps) in-process."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
KEPT = ["caps_smoothness", "compare_arms", "compare_runs", "denormals", "env_speed", "export_latency", "recipe_speed", "released_actor", "reproduce", "throughput"]


def run_script(name: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python benchmarks/<name>.py args`` in a fresh interpreter, its output captured."""
    return subprocess.run([sys.executable, str(BENCHMARKS / f"{name}.py"), *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def released(monkeypatch):
    """benchmarks/released_actor.py as a module (a plain import, benchmarks/ on the path)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import released_actor

    return released_actor


def test_the_released_actors_adapter_builds_their_observation_and_maps_their_commands(released) -> None:
    """benchmarks/released_actor.py: gym-rotor's o1 = (e_x, e_v / 2, b3, (W1 b1 + W2 b2) / pi, e_Ix) and
    o2 = (b1, W3 / pi, e_b1 / pi, e_Ib1) from this env's observation, their integrals restarted where an
    episode starts, and their N / N m commands in this env's action scale, clipped at the motors."""
    import numpy as np
    import torch as th

    from sb3_quadmarl.dynamics.so3 import rotation_z
    from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv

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




@pytest.mark.parametrize("name", KEPT)
def test_every_benchmark_script_documents_its_command_line(name: str) -> None:
    out = run_script(name, "--help", timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage:") and "--" in out.stdout


RELEASED_FILES = ("CTDE_2180.0k_steps_agent_0_solved_789.pth", "CTDE_1440.0k_steps_agent_1_solved_789.pth")  # translation, yaw


def _save_actors(folder: Path, sizes=((15, 4), (6, 1))) -> None:
    """Two gym-rotor actors (fc1 -> ReLU -> fc2 -> ReLU -> fc3 -> tanh, 8 wide) saved as the released
    files are (state dicts under their names), with zero weights: the translation actor commands the
    hover thrust (a_f = -0.14, tau = 0), the yaw actor M3 = 0, whatever they observe."""
    import torch as th

    folder.mkdir(parents=True, exist_ok=True)
    for name, (n_in, n_out), out in zip(RELEASED_FILES, sizes, ([-0.14, 0.0, 0.0, 0.0], [0.0])):
        state = {"fc1.weight": th.zeros(8, n_in), "fc1.bias": th.zeros(8), "fc2.weight": th.zeros(8, 8), "fc2.bias": th.zeros(8),
                 "fc3.weight": th.zeros(n_out, 8), "fc3.bias": th.atanh(th.tensor(out))}
        th.save(state, folder / name)


def test_the_released_actors_fly_the_protocol_into_the_published_rows(tmp_path: Path) -> None:
    """A run on two tiny actors saved in the released format (here in a clone's models/ folder) writes
    the record docs/results/released_actor/protocol.json holds: a row per physics and psi0 with the
    same fields, and each file's sha256."""
    import hashlib

    _save_actors(tmp_path / "gym-rotor" / "models")
    out = run_script("released_actor", str(tmp_path / "gym-rotor"), "--n-starts", "2", "--presets", "--json", str(tmp_path / "rows.json"))
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "rows.json").read_text())
    published = json.loads((ROOT / "docs" / "results" / "released_actor" / "protocol.json").read_text())
    assert [(r["physics"], r["preset"], r["yaw0_deg"], r["n_starts"]) for r in record["rows"]] == [("ode", None, 30.0, 2), ("ode", None, 150.0, 2)]
    assert [sorted(r) for r in record["rows"]] == [sorted(published["rows"][0])] * 2
    assert record["actors"] == published["actors"] == [f"models/{name}" for name in RELEASED_FILES]
    assert record["sha256"] == {n: hashlib.sha256((tmp_path / "gym-rotor" / "models" / n).read_bytes()).hexdigest() for n in RELEASED_FILES}
    assert "psi0  30.0: e_x" in out.stdout and "psi0 150.0: e_x" in out.stdout
    # a hover command from rest neither crashes nor turns: the heading error stays psi0
    for row in record["rows"]:
        assert row["crashes"] == 0 and abs(row["eb1_final_deg"] - row["yaw0_deg"]) < 1.0


@pytest.mark.parametrize("case, message", [
    ("no argument", "the following arguments are required: models"),
    ("missing", "does not exist; give the models/ folder of a gym-rotor clone at branch ACC24"),
    ("a file", "is not a folder; give the models/ folder"),
    ("empty folder", r"CTDE_2180.0k_steps_agent_0_solved_789.pth does not exist: .* is not the models/ folder of gym-rotor's branch ACC24"),
    ("not a state dict", r"CTDE_2180.0k_steps_agent_0_solved_789.pth is not a PyTorch state dict"),
    ("wrong sizes", r"CTDE_1440.0k_steps_agent_1_solved_789.pth is not a gym-rotor actor \(fc1, fc2, fc3\) with 6 inputs and 1 outputs"),
    ("json exists", "rows.json exists; remove it first"),
])
def test_the_released_actors_bad_arguments_are_named(released, tmp_path: Path, capsys, case: str, message: str) -> None:
    args = {"no argument": [], "missing": [str(tmp_path / "nowhere")], "a file": [str(tmp_path / "rows.json")], "empty folder": [str(tmp_path)],
            "json exists": [str(tmp_path / "models"), "--json", str(tmp_path / "rows.json")]}.get(case, [str(tmp_path / "models")])
    (tmp_path / "rows.json").write_text("{}")
    if case == "not a state dict":
        (tmp_path / "models").mkdir()
        for name in RELEASED_FILES:
            (tmp_path / "models" / name).write_text("not torch")
    elif case == "wrong sizes":
        _save_actors(tmp_path / "models", sizes=((15, 4), (4, 1)))  # a yaw actor of 4 inputs
    elif case == "json exists":
        _save_actors(tmp_path / "models")
    with pytest.raises(SystemExit) as exit_info:
        released.main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: ") and re.search(f"error: .*{message}", err), err


def test_recipe_speed_times_a_shipped_config_and_a_variant_of_it(tmp_path: Path) -> None:
    """benchmarks/recipe_speed.py on a tiny budget: one row per case named, the first at ratio 1, each
    saying its zoo config and what it lays over it (the variant's critics 128 wide)."""
    out = run_script("recipe_speed", "--cases", "CTDE paper, critics 128", "CTDE paper", "--steps", "5", "--repeats", "1",
                     "--out", str(tmp_path / "speed.json"))
    assert out.returncode == 0, out.stderr
    results = json.loads((tmp_path / "speed.json").read_text())["results"]
    assert list(results) == ["CTDE paper, critics 128", "CTDE paper"]
    assert results["CTDE paper, critics 128"]["ratio_to_first"] == 1.0 and results["CTDE paper"]["env_steps_per_s"] > 0
    assert {row["config"] for row in results.values()} == {"matd3.yml"}
    assert "critic_net_arch=[128, 128]" in results["CTDE paper, critics 128"]["overrides"]["policy_kwargs"]
    assert results["CTDE paper"]["overrides"] == {"learning_starts": 500}
    assert "CTDE paper, critics 128" in out.stdout
    bad = run_script("recipe_speed", "--steps", "0", timeout=120)
    assert bad.returncode == 2 and "--steps must be >= 1, got 0" in bad.stderr


def test_recipe_speed_profiles_where_a_recipes_training_spends_its_time(tmp_path: Path) -> None:
    """--profile: cProfile's functions and torch's ops for each case, their shares of the total."""
    out = run_script("recipe_speed", "--profile", "--cases", "CTDE recommended", "--steps", "40", "--out", str(tmp_path / "p.json"))
    assert out.returncode == 0, out.stderr
    profile = json.loads((tmp_path / "p.json").read_text())["profiles"]["CTDE recommended"]
    assert profile["steps"] == 40 and profile["total_s"] > 0
    assert 0 < sum(row["own_share"] for row in profile["functions"]) <= 1.0 + 1e-9
    assert any("baddbmm" in row["op"] for row in profile["torch_ops"])  # the batched critics' layers


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the project's git history")
def test_recipe_speed_against_a_revision_times_both_trees_in_fresh_processes(tmp_path: Path) -> None:
    """--against REV: the same case on this tree and on REV's (a temporary worktree, removed after),
    each tree's wall and CPU medians and their ratio; a revision that names no commit is one line."""
    worktrees = subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True, text=True).stdout
    out = run_script("recipe_speed", "--against", "HEAD", "--cases", "SARL recommended", "--steps", "5", "--repeats", "1",
                     "--out", str(tmp_path / "ab.json"))
    assert out.returncode == 0, out.stderr
    table = json.loads((tmp_path / "ab.json").read_text())
    assert list(table["trees"]) == ["this tree", "HEAD"]
    for tree in table["trees"]:
        speed = table["median_env_steps_per_s"][tree]["SARL recommended"]
        assert speed["wall"] > 0 and speed["cpu"] > 0
    ratio = table["ratio_this_to_rev"]["SARL recommended"]
    assert ratio["cpu"] == pytest.approx(table["median_env_steps_per_s"]["this tree"]["SARL recommended"]["cpu"]
                                         / table["median_env_steps_per_s"]["HEAD"]["SARL recommended"]["cpu"])
    assert subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True, text=True).stdout == worktrees
    bad = run_script("recipe_speed", "--against", "no-such-revision", "--cases", "SARL recommended", timeout=120)
    assert bad.returncode != 0 and "--against 'no-such-revision' names no commit" in bad.stderr
