"""The reproduction pipeline at a tiny budget: resumable runs, the table's schema, the figures,
a second invocation that skips what is done, and clear errors on a bad plan."""

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image as mpimg
import pytest
import rl_zoo3
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_quadmarl.experiments.plan import load_plan
from sb3_quadmarl.experiments.report import table_rows, target_checks
from sb3_quadmarl.experiments.runs import RESTORED, RESULT, run_job, run_lock
from sb3_quadmarl.resume import CHECKPOINT
from sb3_quadmarl.zoo import ConfigError

pytestmark = pytest.mark.slow  # trains models or runs the CLIs end to end

ROOT = Path(__file__).resolve().parent.parent
FAST = {"mixed_precision": False}  # bf16 is emulated, 20x slower, on CPUs without AVX-512 BF16 (an AMD EPYC here)
TINY_EVAL = {"eval_freq": 200, "checkpoint_freq": 400, "protocol_starts": 2, "n_eval_episodes": 1}


def reproduce(*args, cwd):
    cmd = [sys.executable, str(ROOT / "benchmarks" / "reproduce.py"), *args]
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_a_stopped_run_resumes_where_its_checkpoint_is(tmp_path):
    plan = load_plan("quick", methods=["ctde"], seeds=[0], n_timesteps=1200, hyperparams={"learning_starts": 200, **FAST},
                     evaluation={**TINY_EVAL, "physics": ["ode"]})
    spec, ev = plan.runs[0], plan.evaluation
    run_dir = tmp_path / spec.name
    assert run_job(spec, tmp_path, ev, threads=1, stop_at_step=700) is None  # an invocation ends mid-run
    state = json.loads((run_dir / CHECKPOINT / "state.json").read_text())
    assert state["num_timesteps"] == 700 and not (run_dir / RESULT).exists()
    algo = rl_zoo3.ALGOS["matd3"]
    assert algo.load(run_dir / CHECKPOINT / "model.zip").num_timesteps == 700

    result = run_job(spec, tmp_path, ev, threads=1)
    final = algo.load(run_dir / "QuadrotorMARL-v0.zip")
    assert final.num_timesteps == 1200  # continued, not restarted from 0
    assert result["eval_curve"]["timesteps"] == [200, 400, 600, 800, 1000, 1200]  # one curve across invocations
    assert len(result["trained_by"]) == 2 and result["trained_by"][0] == result["code"]  # the code of each invocation
    assert not (run_dir / CHECKPOINT).exists()
    rows = result["protocol"]["final"]["ode"]
    assert [r["yaw0_deg"] for r in rows] == [30.0, 150.0] and all(r["n_starts"] == 2 for r in rows)
    acc = EventAccumulator(str(run_dir / "tb" / "QuadrotorMARL-v0" / "ctde_1"))  # one TensorBoard run across invocations
    acc.Reload()
    steps = [e.step for e in acc.Scalars("eval/mean_reward")]
    assert steps[0] == 200 and steps[-1] == 1200
    # a finished run is not trained again
    assert run_job(spec, tmp_path, ev, threads=1) == result


def test_an_invocation_killed_after_a_checkpoint_keeps_its_wall_time(tmp_path):
    """SIGKILL (a process killed outright) gives no chance to write anything at the end: the wall time up
    to the last checkpoint is on disk already, and the resumed invocation adds its own."""
    script = (
        "import sys; from pathlib import Path; from sb3_quadmarl.experiments.plan import load_plan; "
        "from sb3_quadmarl.experiments.runs import run_job; "
        f"plan = load_plan('quick', methods=['ctde'], seeds=[0], n_timesteps=200000, hyperparams={{'learning_starts': 200, **{FAST!r}}}, "
        f"evaluation={{**{TINY_EVAL!r}, 'physics': ['ode']}}); "
        "run_job(plan.runs[0], Path(sys.argv[1]), plan.evaluation, threads=1)"
    )
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall_file = tmp_path / "ctde_seed0" / "wall_s.json"
    try:
        deadline = time.time() + 300
        while not wall_file.exists() and proc.poll() is None and time.time() < deadline:
            time.sleep(0.2)
    finally:
        proc.kill()
        _, err = proc.communicate()
    assert wall_file.exists(), err.decode()[-2000:]
    record = json.loads(wall_file.read_text())
    assert record["wall_s"] > 0 and len(record["code_per_invocation"]) == 1
    plan = load_plan("quick", methods=["ctde"], seeds=[0], n_timesteps=1200, hyperparams={"learning_starts": 200, **FAST},
                     evaluation={**TINY_EVAL, "physics": ["ode"]})
    step = json.loads((tmp_path / "ctde_seed0" / CHECKPOINT / "state.json").read_text())["num_timesteps"]
    assert 400 <= step < 1200
    result = run_job(plan.runs[0], tmp_path, plan.evaluation, threads=1)
    assert result["wall_s"] > record["wall_s"] and len(result["trained_by"]) == 2
    assert 0 < record["cpu_s"] < result["cpu_s"]  # the training process's CPU time, summed over the invocations too


def test_a_run_in_use_by_another_process_is_left_alone(tmp_path):
    plan = load_plan("quick", methods=["sarl"], seeds=[0], n_timesteps=300, evaluation=TINY_EVAL)
    with run_lock(tmp_path, plan.runs[0].name) as mine:
        assert mine
        with run_lock(tmp_path, plan.runs[0].name) as again:
            assert not again
        assert run_job(plan.runs[0], tmp_path, plan.evaluation) is None
    assert not (tmp_path / plan.runs[0].name).exists()


def test_command_writes_the_table_and_figures_and_skips_done_runs(tmp_path):
    args = ["--budget", "quick", "--methods", "ctde", "sarl", "--seeds", "0", "--steps", "600", "--jobs", "2",
            "--runs-dir", "runs", "--out", "out", "-params", "learning_starts:200", "mixed_precision:False",
            "--eval", *(f"{k}:{v}" for k, v in TINY_EVAL.items())]
    reproduce(*args, cwd=tmp_path)
    out = tmp_path / "out"
    rows = json.loads((out / "table.json").read_text())
    keys = {"method": str, "physics": str, "yaw0_deg": int, "ex_cm": float, "eb1_deg": float, "crashes": int,
            "n_starts": int, "train_steps": int, "seeds": int}
    for row in rows:
        for key, kind in keys.items():
            assert isinstance(row[key], kind), (key, row)
    cells = {(r["method"], r["physics"], r["yaw0_deg"]) for r in rows}
    assert cells == {(m, p, y) for m in ("sarl", "ctde", "geometric") for p in ("ode", "pybullet") for y in (30, 150)}
    geo = [r for r in rows if r["method"] == "geometric"]
    assert all(r["crashes"] == 0 and r["ex_cm"] < 3.0 for r in geo)  # the reference row is a real controller
    learned = [r for r in rows if r["method"] == "ctde"]
    assert all(r["train_steps"] == 600 and r["seeds"] == 1 and r["n_starts"] == 2 for r in learned)
    assert all(isinstance(r["code"], str) for r in json.loads((out / "runs.json").read_text()))  # which code made it
    runs = json.loads((out / "runs.json").read_text())
    assert {r["method"] for r in runs} == {"ctde", "sarl"}
    md = (out / "table.md").read_text()
    assert "| CTDE | ours |" in md and "| | paper | 5.81 | 1.81 | 5.81 | 13.60 | 5.90 | 1.89 | 10.10 | 16.00 |" in md
    assert "| geometric | ours |" in md and "DTDE" not in md  # only what was run
    checks = json.loads((out / "targets.json").read_text())  # no DTDE run: no ordering check
    assert [c["target"] for c in checks if "CTDE <= DTDE" in c["target"]] == [] and len(checks) == 7  # with every seed and the aim
    assert checks[-1]["passed"] and checks[-1]["target"].startswith("CTDE trains one seed in at most 1 h")  # its wall time
    assert not any("collapse" in c["target"] for c in checks)  # the quick budget keeps no best-protocol model
    assert "The reproduction's targets:" in md and "- missed: CTDE, training env, 30 deg" in md  # 600 steps
    for fig in ("learning_curves.png", "trajectories_ode.png", "trajectories_pybullet.png"):
        assert mpimg.imread(out / fig).shape[0] > 100
    stamp = (tmp_path / "runs" / "ctde_seed0" / "QuadrotorMARL-v0.zip").stat().st_mtime
    again = reproduce(*args, cwd=tmp_path)
    assert "2 of 2 runs done; training 0" in again
    assert (tmp_path / "runs" / "ctde_seed0" / "QuadrotorMARL-v0.zip").stat().st_mtime == stamp
    listing = reproduce("--list", *args, cwd=tmp_path)
    assert listing.count("done") == 2
    # a fresh checkout has the published outputs but not the runs: --report restores them and keeps
    # the figures of flights it cannot redraw
    published = {f: (out / f).read_bytes() for f in ("table.json", "runs.json", "trajectories_ode.png", "trajectories_pybullet.png")}
    shutil.rmtree(tmp_path / "runs")
    fresh = reproduce("--report", *args, cwd=tmp_path)
    assert "2 run(s) restored from the published results" in fresh
    assert {f: (out / f).read_bytes() for f in published} == published


def test_table_averages_over_seeds_and_sums_crashes():
    def result(seed, ex, crashes):
        row = {"yaw0_deg": 30.0, "ex_cm": ex, "eb1_deg": 2.0 * ex, "crashes": crashes, "n_starts": 10, "smoothness": 0.0}
        return {"method": "ctde", "seed": seed, "train_steps": 5, "protocol": {"final": {"ode": [row]}}}

    (row,) = table_rows([result(1, 4.0, 1), result(0, 2.0, 0)])
    assert row["ex_cm"] == pytest.approx(3.0) and row["eb1_deg"] == pytest.approx(6.0)
    assert row["crashes"] == 1 and row["n_starts"] == 20 and row["seeds"] == 2
    assert row["seed_ids"] == [0, 1] and row["ex_cm_per_seed"] == [2.0, 4.0]


def test_target_checks_follow_the_paper_targets():
    paper_like = {"sarl": (35.0, 12.2), "dtde": (12.0, 2.1), "ctde": (5.5, 1.7)}
    rows = [{"method": m, "physics": p, "yaw0_deg": y, "ex_cm": ex, "eb1_deg": eb, "crashes": 0, "n_starts": 100, "train_steps": 300_000}
            for m, (ex, eb) in paper_like.items() for p in ("ode", "pybullet") for y in (30, 150)]
    checks = target_checks(rows)
    assert len(checks) == 8 and all(c["passed"] for c in checks)
    assert checks[5]["target"] == "CTDE, PyBullet, 150 deg: e_x <= 10.1 cm and e_b1 <= 16.0 deg"
    rows[-1] = {**rows[-1], "ex_cm": 12.5, "crashes": 1}  # CTDE, pybullet, 150: worse than DTDE and the paper, one crash
    failed = [c["target"] for c in target_checks(rows) if not c["passed"]]
    assert failed == ["e_x: CTDE <= DTDE < SARL (pybullet, 150 deg)", "CTDE, PyBullet, 150 deg: e_x <= 10.1 cm and e_b1 <= 16.0 deg",
                      "no CTDE crash in any condition"]
    rows = [{**r, "train_steps": 1_500_000} for r in rows if r["yaw0_deg"] == 30 and r["physics"] == "ode"]
    assert [c["passed"] for c in target_checks(rows)] == [True, True, True, False]  # ordering, 30 deg, crashes, steps


def test_collapse_and_wall_time_are_checked_per_ctde_seed():
    def ctde(ex_per_seed, walls=None):
        row = {"method": "ctde", "physics": "ode", "yaw0_deg": 30, "ex_cm": sum(ex_per_seed) / 3, "eb1_deg": 1.0, "crashes": 0,
               "n_starts": 300, "train_steps": 300_000, "seed_ids": [0, 1, 2], "ex_cm_per_seed": ex_per_seed}
        return [{**row, "wall_h_per_seed": walls}] if walls else [row]

    best = ctde([4.0, 4.0, 4.0])
    checks = {c["target"].split(":")[0]: c for c in target_checks(ctde([5.0, 3.0, 4.9], [0.8, 0.95, 1.0]), best)}
    assert checks["no CTDE collapse"]["passed"]  # 5.0 is 25 % above 4.0, and a final better than the best is fine
    assert checks["CTDE trains one seed in at most 1 h (the aim)"]["passed"]
    checks = {c["target"].split(":")[0]: c for c in target_checks(ctde([4.0, 5.1, 4.0], [0.8, 1.2, 1.0]), best)}
    assert not checks["no CTDE collapse"]["passed"] and "seed 1: 5.10 against 4.00 cm (1.27x)" in checks["no CTDE collapse"]["detail"]
    assert not checks["CTDE trains one seed in at most 1 h (the aim)"]["passed"]
    assert "seed 1: 1.20 h" in checks["CTDE trains one seed in at most 1 h (the aim)"]["detail"]
    assert not any("collapse" in c["target"] or "1 h" in c["target"] for c in target_checks(ctde([9.0, 9.0, 9.0])))  # no best rows


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"budget": "huge"}, "unknown budget 'huge'"),
        ({"budget": "quick", "methods": ["marl"]}, "unknown method 'marl'"),
        ({"budget": "quick", "evaluation": {"eval_every": 5}}, "unknown key(s) ['eval_every']"),
        ({"budget": "quick", "evaluation": {"physics": ["ode", "bulet"]}}, "unknown physics backend(s) ['bulet']"),
    ],
)
def test_bad_plans_are_refused(kwargs, message):
    with pytest.raises(ConfigError) as info:
        load_plan(**kwargs)
    assert message in str(info.value)


def test_a_bad_override_fails_before_any_run(tmp_path):
    cmd = [sys.executable, str(ROOT / "benchmarks" / "reproduce.py"), "--budget", "quick", "--runs-dir", "runs", "-params", "lerning_rate:0.1"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2 and "unknown key(s) ['lerning_rate']" in proc.stderr
    assert not (tmp_path / "runs").exists()


def _reproduce_module():
    """benchmarks/reproduce.py as a module: a plain import, benchmarks/ on the path."""
    if str(ROOT / "benchmarks") not in sys.path:
        sys.path.append(str(ROOT / "benchmarks"))
    import reproduce

    return reproduce


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--budget", "quick"], "docs/results"),
        (["--budget", "quick", "--report", "--runs-dir", "logs/reproduce/quick"], "docs/results"),
        (["--budget", "paper"], "docs/results/paper"),
        (["--budget", "quick", "--out", "mine"], "mine"),
        (["--budget", "quick", "--methods", "ctde", "--seeds", "0", "--runs-dir", "logs/variant"], "logs/variant/results"),
        (["--budget", "quick", "-params", "env_kwargs:dict(k_x_abs=3.0)"], "logs/reproduce/quick/results"),
        (["--budget", "quick", "--steps", "1000"], "logs/reproduce/quick/results"),
    ],
)
def test_a_changed_plan_never_writes_over_the_published_outputs(argv, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cli = _reproduce_module()
    _, out = cli.output_dirs(cli.parse_args(argv))
    assert out == Path(expected)


def test_published_results_stand_in_for_runs_a_fresh_checkout_lacks(tmp_path):
    """A committed runs.json whose run matches (method, arm, seed, steps, overrides) becomes that
    run's result.json; a run that differs in any of them is left to train."""
    restore_published = _reproduce_module().restore_published
    plan = load_plan("quick", methods=["ctde"], seeds=[0, 1], n_timesteps=600, hyperparams={"learning_starts": 200})
    mine, other = plan.runs
    published = {"method": "ctde", "arm": None, "seed": 0, "train_steps": 600, "hyperparams": dict(mine.hyperparams),
                 "eval_curve": {"timesteps": [200, 400], "mean_return": [5.0, 7.0]}, "protocol": {}}
    out = tmp_path / "out"
    out.mkdir()
    wrong_steps = {**published, "seed": 1, "train_steps": 900}
    (out / "runs.json").write_text(json.dumps([published, wrong_steps]))
    assert restore_published(plan.runs, tmp_path / "runs", out) == [mine.name]
    result = json.loads((tmp_path / "runs" / mine.name / RESULT).read_text())
    assert result["eval_curve"] == published["eval_curve"] and result[RESTORED] == str(out / "runs.json")
    assert not (tmp_path / "runs" / other.name / RESULT).exists()
    assert restore_published(plan.runs, tmp_path / "runs", out) == []  # already there


def test_output_folders_are_checked_before_any_training(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    cmd = [sys.executable, str(ROOT / "benchmarks" / "reproduce.py"), "--budget", "quick", "--methods", "ctde", "--seeds", "0",
           "--runs-dir", str(tmp_path / "runs"), "--out", str(blocker / "out")]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and f"--out {blocker / 'out'}: cannot be created: {blocker} is a file" in proc.stderr
    assert not (tmp_path / "runs").exists()


def test_every_ctde_seed_and_the_mean_aim_are_checked_and_the_seed_statistics_are_the_closed_forms():
    """A CTDE row whose seeds fly 2, 4 and 9 cm: the mean (5.0) meets the paper's 5.81 but not the 4.0 aim,
    seed 2 misses the every-seed target; over the seeds the mean is 5.0 inside its interval, the IQM of
    three runs their mean, the range 2-9; a row of one seed gets no statistics."""
    pytest.importorskip("rliable")
    from sb3_quadmarl.experiments.report import markdown_seed_statistics, seed_statistics

    row = {"method": "ctde", "physics": "ode", "yaw0_deg": 30, "ex_cm": 5.0, "eb1_deg": 1.5, "crashes": 0, "n_starts": 300,
           "train_steps": 150_000, "seed_ids": [0, 1, 2], "ex_cm_per_seed": [2.0, 4.0, 9.0], "eb1_deg_per_seed": [1.0, 1.5, 2.0]}
    checks = {c["target"]: c for c in target_checks([row])}
    every = checks["every CTDE seed: e_x (training env, 30 deg) <= 5.81 cm"]
    assert not every["passed"] and every["detail"] == "seed 0: 2.00, seed 1: 4.00, seed 2: 9.00"
    assert not checks["CTDE mean e_x (training env, 30 deg) <= 4.0 cm (the aim)"]["passed"]
    assert checks["CTDE, training env, 30 deg: e_x <= 5.81 cm and e_b1 <= 1.81 deg"]["passed"]
    assert target_checks([{**row, "ex_cm_per_seed": [2.0, 4.0, 5.8], "ex_cm": 3.93}])[1:3] == [
        {"target": "every CTDE seed: e_x (training env, 30 deg) <= 5.81 cm", "passed": True, "detail": "seed 0: 2.00, seed 1: 4.00, seed 2: 5.80"},
        {"target": "CTDE mean e_x (training env, 30 deg) <= 4.0 cm (the aim)", "passed": True, "detail": "3.93 cm"}]
    (stats,) = seed_statistics([row, {**row, "physics": "pybullet", "seed_ids": [0], "ex_cm_per_seed": [3.0], "eb1_deg_per_seed": [2.0]}], reps=200)
    ex = stats["ex_cm"]
    assert ex["mean"] == pytest.approx(5.0) and ex["iqm"] == pytest.approx(5.0) and (ex["min"], ex["max"]) == (2.0, 9.0)
    assert 2.0 <= ex["mean_ci"][0] < 5.0 < ex["mean_ci"][1] <= 9.0
    assert stats["eb1_deg"]["mean"] == pytest.approx(1.5)
    assert "| CTDE | training env 30° | 0, 1, 2 | 5.00 [" in markdown_seed_statistics([stats])
