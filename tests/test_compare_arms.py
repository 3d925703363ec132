"""benchmarks/compare_arms.py and sb3_quadmarl.experiments.compare: rliable's statistics of a study's arms
against its baseline, on result records built from a published one with other numbers."""

import copy
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

pytest.importorskip("rliable")

from sb3_quadmarl.experiments import compare  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
PUBLISHED = ROOT / "docs" / "results" / "recommended" / "runs.json"
TEMPLATE = json.loads(PUBLISHED.read_text())[0]  # a CTDE record of the recommended recipe
REPS = 200


def record(arm: str | None, seed: int, ex_ode_30: float, eb1_pybullet_150: float = 15.0, crashes: tuple[int, int, int, int] = (0, 0, 0, 0),
           method: str = "ctde") -> dict:
    """The published record with ``arm``, ``seed`` and these numbers in its final model's protocol: ē_x of
    ode at 30°, ē_b1 of PyBullet at 150°, and the crashes of (ode 30°, ode 150°, pybullet 30°, pybullet 150°);
    the other errors are the seed's own (ē_b1 at ode 30° = seed / 100, ē_x at PyBullet 150° = 2 x ex_ode_30)."""
    res = copy.deepcopy(TEMPLATE)
    res.update(arm=arm, seed=seed, method=method)
    cells = {("ode", 30.0): (ex_ode_30, seed / 100.0), ("ode", 150.0): (ex_ode_30 + 0.3, 14.0),
             ("pybullet", 30.0): (6.0, 2.3), ("pybullet", 150.0): (2.0 * ex_ode_30, eb1_pybullet_150)}
    crash_of = dict(zip(cells, crashes))
    for physics, rows in res["protocol"]["final"].items():
        for row in rows:
            row["ex_cm"], row["eb1_deg"] = cells[(physics, row["yaw0_deg"])]
            row["crashes"] = crash_of[(physics, row["yaw0_deg"])]
    return res


def row_of(comparison: dict, metric: str, arm: str) -> dict:
    return next(r for r in comparison["metrics"][metric]["arms"] if r["arm"] == arm)


def test_an_arm_worse_in_every_seed_than_every_recipe_seed_has_the_recipe_better_with_certainty() -> None:
    """P(recipe better) is 1 (interval [1, 1]) for an arm whose every run has the larger error, 0 for one
    whose every run has the smaller: lower is better. The delta of means is the arm's mean minus the recipe's."""
    recipe, worse, better = [4.0, 5.0, 6.5], [7.0, 8.0, 9.0], [1.0, 2.0, 3.5]
    results = [record(arm, 100 + i, ex) for arm, values in (("recipe", recipe), ("worse", worse), ("better", better))
               for i, ex in enumerate(values)]
    results += [record("shifted", 101 + i, ex) for i, ex in enumerate(recipe)]  # seeds 101-103: ē_b1 (ode, 30°) partly tied
    c = compare.compare_arms(results, reps=REPS)
    w, b = row_of(c, "ex_ode_30", "worse"), row_of(c, "ex_ode_30", "better")
    assert w["p_baseline_better"] == 1.0 and w["p_baseline_better_ci"] == [1.0, 1.0]
    assert b["p_baseline_better"] == 0.0 and b["p_baseline_better_ci"] == [0.0, 0.0]
    assert w["delta_mean"] == pytest.approx(np.mean(worse) - np.mean(recipe)) and w["delta_mean"] > 0
    assert b["delta_mean"] == pytest.approx(np.mean(better) - np.mean(recipe)) and b["delta_mean"] < 0
    assert row_of(c, "ex_ode_30", "recipe")["p_baseline_better"] is None  # the baseline is not compared with itself
    base, shifted = [s / 100.0 for s in (100, 101, 102)], [s / 100.0 for s in (101, 102, 103)]  # ē_b1 (ode, 30°) = seed / 100
    closed = np.mean([(a < o) + 0.5 * (a == o) for a in base for o in shifted])  # 7 / 9: two ties count half
    assert closed == pytest.approx(7 / 9) and row_of(c, "eb1_ode_30", "shifted")["p_baseline_better"] == pytest.approx(closed)


def test_the_mean_iqm_range_and_crashes_are_the_closed_forms() -> None:
    """Mean: numpy's; IQM: scipy's 25 % trimmed mean (it drops a quarter of 8 runs at each end); range:
    min and max; crashes: the sum over the run's four conditions; CPU hours: the record's cpu_s / 3600, a
    run that did not count it left out."""
    rng = np.random.default_rng(7)
    recipe, arm = rng.uniform(3, 9, 8), rng.uniform(3, 9, 5)
    crashes = [(i % 2, 0, i, 1) for i in range(8)]
    results = [record("recipe", 100 + i, ex, crashes=crashes[i]) for i, ex in enumerate(recipe)]
    results += [record("lr_paper", 100 + i, ex) for i, ex in enumerate(arm)]
    for i, res in enumerate(results[:8]):
        res["cpu_s"] = None if i == 0 else 1800.0 * i
    c = compare.compare_arms(results, reps=REPS)
    for name, values in (("recipe", recipe), ("lr_paper", arm)):
        r = row_of(c, "ex_ode_30", name)
        assert r["n"] == len(values) and r["mean"] == pytest.approx(np.mean(values))
        assert r["iqm"] == pytest.approx(scipy.stats.trim_mean(values, 0.25))
        assert (r["min"], r["max"]) == (pytest.approx(values.min()), pytest.approx(values.max()))
        assert row_of(c, "ex_pybullet_150", name)["mean"] == pytest.approx(2.0 * np.mean(values))
    assert row_of(c, "ex_ode_30", "recipe")["iqm"] != pytest.approx(np.mean(recipe))  # the trim drops runs here
    assert row_of(c, "crashes", "recipe")["values"] == [float(sum(k)) for k in crashes]
    assert row_of(c, "crashes", "recipe")["mean"] == pytest.approx(np.mean([sum(k) for k in crashes]))
    cpu = row_of(c, "cpu_h", "recipe")
    assert cpu["seeds"] == list(range(101, 108)) and cpu["values"] == pytest.approx([0.5 * i for i in range(1, 8)])


def test_intervals_hold_their_estimate_and_reproduce_with_the_seed() -> None:
    """Each interval contains its point estimate; the same seed gives the same intervals, another seed others,
    and numpy's global RNG (which rliable's bootstrap draws from) is left as it was."""
    rng = np.random.default_rng(3)
    results = [record(arm, 100 + i, ex, eb1_pybullet_150=eb1) for arm in ("recipe", "one_step")
               for i, (ex, eb1) in enumerate(zip(rng.uniform(3, 9, 4), rng.uniform(12, 20, 4)))]
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    first = compare.compare_arms(results, reps=REPS, seed=5)
    assert np.array_equal(np.random.get_state()[1], before)
    again, other = compare.compare_arms(results, reps=REPS, seed=5), compare.compare_arms(results, reps=REPS, seed=6)
    assert json.dumps(first) == json.dumps(again)
    assert json.dumps(first) != json.dumps(other)
    for block in first["metrics"].values():
        for r in block["arms"]:
            for key in ("mean", "iqm"):
                lo, hi = r[f"{key}_ci"]
                assert lo <= r[key] <= hi
            if r["p_baseline_better_ci"] is not None:
                lo, hi = r["p_baseline_better_ci"]
                assert 0.0 <= lo <= r["p_baseline_better"] <= hi <= 1.0
    spread = row_of(first, "ex_ode_30", "one_step")["mean_ci"]
    assert spread[0] < spread[1]  # four different runs: a real interval, not a point


def test_the_overlap_flags_name_the_arms_that_get_more_seeds() -> None:
    """An arm far from the recipe in both main metrics is not flagged; one close to it in ē_x (ode, 30°)
    alone, or in ē_b1 (PyBullet, 150°) alone, is flagged in that metric and gets more seeds; an arm of one
    seed has its n and mean but no interval and no verdict."""
    recipe = [(4.0, 15.0), (5.0, 15.5), (6.0, 16.0)]
    arms = {"recipe": recipe, "far": [(20.0, 40.0), (21.0, 41.0), (22.0, 42.0)],
            "close_ex": [(4.5, 40.0), (5.5, 41.0), (6.5, 42.0)], "close_eb1": [(20.0, 15.2), (21.0, 15.8), (22.0, 16.1)],
            "single": [(5.0, 15.5)]}
    results = [record(arm, 100 + i, ex, eb1) for arm, cells in arms.items() for i, (ex, eb1) in enumerate(cells)]
    c = compare.compare_arms(results, reps=REPS)
    assert c["overlapping"] == {"ex_ode_30": ["close_ex"], "eb1_pybullet_150": ["close_eb1"]}
    assert c["more_seeds"] == ["close_eb1", "close_ex"] and c["undecided"] == ["single"]
    single = row_of(c, "ex_ode_30", "single")
    assert single["n"] == 1 and single["mean"] == 5.0 and single["mean_ci"] is None and single["iqm_ci"] is None
    assert single["overlaps_baseline"] is None and single["p_baseline_better_ci"] is None
    assert row_of(c, "ex_ode_30", "far")["overlaps_baseline"] is False
    assert compare.overlaps([1.0, 2.0], [2.0, 3.0]) and not compare.overlaps([1.0, 2.0], [2.1, 3.0])
    assert compare.overlaps([0.0, 5.0], [1.0, 2.0]) and compare.overlaps(None, [1.0, 2.0]) is None


def test_a_published_runs_json_counts_its_runs_under_their_recipe() -> None:
    """docs/results/recommended/runs.json: its CTDE runs (no arm) are the arm ``recommended``, their values the records'."""
    records = json.loads(PUBLISHED.read_text())
    ctde = sorted((r for r in records if r["method"] == "ctde"), key=lambda r: r["seed"])
    c = compare.compare_arms(compare.read_runs_json(PUBLISHED), baseline="recommended", reps=REPS)
    r = row_of(c, "eb1_pybullet_150", "recommended")
    assert r["seeds"] == [x["seed"] for x in ctde]
    assert r["values"] == [next(row["eb1_deg"] for row in x["protocol"]["final"]["pybullet"] if row["yaw0_deg"] == 150.0) for x in ctde]


def test_rliable_is_imported_where_it_is_used_and_its_absence_is_named() -> None:
    """Importing the package or the comparison module loads no rliable; without it, the first statistic
    asks for the stats extra."""
    code = ("import json, sys\n"
            "import sb3_quadmarl, sb3_quadmarl.experiments.compare as compare\n"
            "loaded = [m for m in ('rliable', 'arch') if m in sys.modules]\n"
            "sys.modules['rliable'] = None  # as if it were not installed\n"
            "try:\n"
            "    compare.mean_and_iqm([1.0, 2.0])\n"
            "    message = None\n"
            "except ImportError as exc:\n"
            "    message = str(exc)\n"
            "print(json.dumps({'loaded': loaded, 'message': message}))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["loaded"] == []
    assert out["message"].startswith('the arm comparison needs rliable: pip install -e ".[stats]"')


def write_runs(root: Path, runs: dict[str, list[float]]) -> None:
    """``root/<arm>/ctde_seed<k>/result.json`` as reproduce.py lays them out, seeds from 100."""
    for arm, values in runs.items():
        for i, ex in enumerate(values):
            folder = root / arm / f"ctde_seed{100 + i}"
            folder.mkdir(parents=True)
            (folder / "result.json").write_text(json.dumps(record(arm, 100 + i, ex, eb1_pybullet_150=15.0 + ex / 10.0)))


def test_the_script_writes_the_tables_the_json_and_rliables_figure(tmp_path: Path) -> None:
    """End to end on a runs folder: comparison.md (a table per metric with the plan's descriptions),
    comparison.json (the numbers of the runs, not of the DTDE run or the failed attempt beside them),
    intervals.png, the reproduce.py command for the overlapping arm's next seeds, and the summary rows
    written between the markers of an ablation file, the rest of it as it was."""
    runs = tmp_path / "runs"
    write_runs(runs, {"recipe": [4.0, 5.0, 6.0], "one_step": [4.5, 5.5, 6.5], "no_q_offset": [20.0, 21.0, 22.0]})
    before, after = "# Ablation\n\nrows above\n", "\nrows below\n"
    ablation = tmp_path / "ablation.md"
    ablation.write_text(f"{before}{compare.BLOCK[0]}\nan old table\n{compare.BLOCK[1]}{after}")
    for stray in ("recipe/ctde_seed100.failed-20250101-000000", "recipe/dtde_seed100"):
        (runs / stray).mkdir()
        (runs / stray / "result.json").write_text(json.dumps(record("recipe", 100, 99.0)))
    out = subprocess.run([sys.executable, str(BENCHMARKS / "compare_arms.py"), "--runs-dir", str(runs), "--out", str(tmp_path / "cmp"),
                          "--reps", str(REPS), "--ablation", str(ablation)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    md = (tmp_path / "cmp" / "comparison.md").read_text()
    text = ablation.read_text()
    assert text.startswith(before + compare.BLOCK[0] + "\n| arm |") and text.endswith(compare.BLOCK[1] + after)
    assert "an old table" not in text
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    assert [row.split(" | ")[0] for row in rows] == ["| `recipe`", "| `one_step`", "| `no_q_offset`"]
    assert rows[2].split(" | ")[3].endswith("; +16.00 [+16.00, +16.00] (3)")  # ē_x: 16 cm worse on each paired seed
    assert rows[0] in md  # the same summary heads comparison.md
    data = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert (tmp_path / "cmp" / "intervals.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [md.count(f"## {m.name}: {m.label}") for m in compare.METRICS] == [1] * len(compare.METRICS)
    assert "one-step TD targets (paper) instead of 3-step returns" in md  # the plan's description of one_step
    assert row_of(data, "ex_ode_30", "recipe")["values"] == [4.0, 5.0, 6.0]
    assert [r["arm"] for r in data["metrics"]["ex_ode_30"]["arms"]] == ["recipe", "one_step", "no_q_offset"]  # the plan's order, not the alphabet's
    assert data["more_seeds"] == ["one_step"]
    command = f"python benchmarks/reproduce.py --plan zoo_configs/leave_one_out.yml --budget screen --methods ctde --seeds 103 104 --arms recipe one_step --runs-dir {runs}"
    assert data["command"] == command and out.stdout.rstrip().endswith(command)


@pytest.fixture
def script(monkeypatch):
    """benchmarks/compare_arms.py as a module (benchmarks/ on the path)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import compare_arms

    return compare_arms


@pytest.mark.parametrize("case, message", [
    ("missing", r"--runs-dir \S+nowhere does not exist"),
    ("empty", r"no <arm>/ctde_seed<k>/result.json under "),
    ("no recipe", r"no baseline arm 'recipe' among the runs \(found \['lr_paper'\]\); name another with --baseline"),
    ("other baseline", r"no baseline arm 'paper' among the runs \(found \['lr_paper', 'recipe'\]\)"),
    ("runs-json missing", r"--runs-json \S+nothing.json does not exist"),
    ("not records", r"--runs-json \S+ is not a list of result records"),
    ("no model", r"no run has a 'best_protocol' model in its protocol"),
    ("no markers", r"the file needs the lines '<!-- leave-one-out: start"),
])
def test_bad_inputs_are_named_in_one_line(script, tmp_path: Path, capsys, case: str, message: str) -> None:
    runs = tmp_path / "runs"
    runs.mkdir()
    args = ["--runs-dir", str(runs), "--reps", str(REPS)]
    if case == "missing":
        args[1] = str(tmp_path / "nowhere")
    elif case in ("no recipe", "other baseline"):
        write_runs(runs, {"lr_paper": [4.0, 5.0]} if case == "no recipe" else {"lr_paper": [4.0, 5.0], "recipe": [4.0]})
        args += ["--baseline", "paper"] if case == "other baseline" else []
    elif case in ("runs-json missing", "not records"):
        (tmp_path / "bad.json").write_text(json.dumps({"method": "ctde"}))
        args = ["--runs-json", str(tmp_path / ("nothing.json" if case == "runs-json missing" else "bad.json")), "--out", str(tmp_path / "o")]
    elif case == "no markers":
        write_runs(runs, {"recipe": [4.0, 5.0]})
        (tmp_path / "ablation.md").write_text("a summary without the block\n")
        args += ["--ablation", str(tmp_path / "ablation.md")]
    elif case == "no model":
        write_runs(runs, {"recipe": [4.0, 5.0]})
        args += ["--model", "best_protocol"]
        for path in runs.glob("*/*/result.json"):
            res = json.loads(path.read_text())
            del res["protocol"]["best_protocol"]
            path.write_text(json.dumps(res))
    assert script.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("compare_arms.py: error: ")
    assert re.search(message, err), err
    if case == "no markers":
        assert (tmp_path / "ablation.md").read_text() == "a summary without the block\n"  # nothing written


def test_the_paired_delta_holds_the_seed_fixed_where_the_unpaired_intervals_overlap() -> None:
    """An arm exactly 1 cm worse than the recipe on each of its seeds, where the seeds themselves spread 2-9
    cm: the unpaired mean intervals overlap, the paired delta is +1 with the interval [1, 1]; seeds only one
    arm ran are left out of the pairs, and an arm sharing no seed has no paired delta."""
    recipe = {100: 2.0, 101: 9.0, 102: 5.0, 103: 3.0}
    results = [record("recipe", s, ex) for s, ex in recipe.items()]
    results += [record("worse_by_1", s, recipe[s] + 1.0) for s in (100, 101, 102)] + [record("worse_by_1", 104, 50.0)]
    results += [record("elsewhere", s, 4.0 + s % 2) for s in (200, 201)]
    c = compare.compare_arms(results, reps=REPS)
    w = row_of(c, "ex_ode_30", "worse_by_1")
    assert w["overlaps_baseline"] is True
    assert w["paired_seeds"] == [100, 101, 102]
    assert w["paired_delta"] == pytest.approx(1.0) and w["paired_delta_ci"] == pytest.approx([1.0, 1.0])
    e = row_of(c, "ex_ode_30", "elsewhere")
    assert e["paired_seeds"] == [] and e["paired_delta"] is None and e["paired_delta_ci"] is None
    assert row_of(c, "ex_ode_30", "recipe")["paired_delta"] is None
    table = compare.markdown(c)
    assert "| +1.00 [+1.00, +1.00] (3) |" in table


def test_the_next_command_trains_in_a_runs_folder_never_in_the_published_copies(script, tmp_path: Path, monkeypatch) -> None:
    """Read from docs/results/..., the printed command first copies those results into logs/leave_one_out
    (so their runs are skipped) and trains there; read from a runs folder, it trains in that folder."""
    monkeypatch.chdir(ROOT)
    args = script.parse_args(["--runs-dir", "docs/results/leave_one_out/arms"])
    command = script.next_command(args, ["one_step"])
    copy, train = command.split(" && python ")
    assert copy == "mkdir -p logs/leave_one_out && cp -r docs/results/leave_one_out/arms/. logs/leave_one_out/"
    assert train.endswith("--arms recipe one_step --runs-dir logs/leave_one_out") and "docs/results" not in train
    own = script.next_command(script.parse_args(["--runs-dir", str(tmp_path / "runs")]), ["one_step"])
    assert own.startswith("python benchmarks/reproduce.py ") and own.endswith(f"--runs-dir {tmp_path / 'runs'}")
