"""The reproduction's outputs from finished runs: the table (paper layout, ``table.json``) with its
over-seeds statistics and targets, the learning-curve figure, the trajectory figures and the raw
per-run JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.envs.vec_env import QuadrotorVecEnv
from sb3_quadmarl.experiments.compare import MIN_RUNS, mean_and_iqm
from sb3_quadmarl.experiments.plan import Evaluation, run_name
from sb3_quadmarl.experiments.runs import RESTORED, TRAJECTORIES, evaluate_policy_protocol
from sb3_quadmarl.plots import learning_curves, trajectory_figure

METHOD_ORDER = ("sarl", "dtde", "ctde", "geometric")
# Table II of the paper (1.5M steps, 5 seeds): (physics, psi0) -> (e_x cm, e_b1 deg); None = crashed
PAPER_TABLE = {
    "sarl": {("ode", 30): (35.0, 12.2), ("ode", 150): (40.4, 136.7), ("pybullet", 30): (34.3, 12.5), ("pybullet", 150): None},
    "dtde": {("ode", 30): (12.0, 2.10), ("ode", 150): (12.0, 13.8), ("pybullet", 30): (12.2, 2.19), ("pybullet", 150): (14.4, 16.9)},
    "ctde": {("ode", 30): (5.81, 1.81), ("ode", 150): (5.81, 13.6), ("pybullet", 30): (5.90, 1.89), ("pybullet", 150): (10.1, 16.0)},
}


def table_rows(results: list[dict], model: str = "final") -> list[dict]:
    """One row per (method, physics, psi0): errors averaged over seeds, crashes summed, per-seed values alongside.

    :param results: the runs' result records.
    :param model: which model's protocol (``final``, ``best``, ``best_protocol``).
    """
    grouped: dict[tuple, list[tuple[int, dict, int]]] = {}
    for res in results:
        for physics, rows in res["protocol"].get(model, {}).items():
            for row in rows:
                grouped.setdefault((res["method"], physics, int(row["yaw0_deg"])), []).append((res["seed"], row, res["train_steps"]))
    walls = {(res["method"], res["seed"]): res.get("wall_s", 0.0) / 3600.0 for res in results}
    cpus = {(res["method"], res["seed"]): None if res.get("cpu_s") is None else res["cpu_s"] / 3600.0 for res in results}
    recipes = {res["method"]: "geometric controller" if res["method"] == "geometric" else res.get("arm") or res.get("recipe") or "paper"
               for res in results}  # a run's arm, else its budget's recipe
    out = []
    for (method, physics, yaw0), items in sorted(grouped.items(), key=lambda kv: (METHOD_ORDER.index(kv[0][0]), *kv[0][1:])):
        items.sort(key=lambda it: it[0])
        rows, seeds = [r for _, r, _ in items], [s for s, _, _ in items]
        out.append({
            "method": method, "physics": physics, "yaw0_deg": yaw0,
            "ex_cm": float(np.mean([r["ex_cm"] for r in rows])), "eb1_deg": float(np.mean([r["eb1_deg"] for r in rows])),
            "crashes": int(sum(r["crashes"] for r in rows)), "n_starts": int(sum(r["n_starts"] for r in rows)),
            "train_steps": int(items[0][2]), "seeds": len(rows), "seed_ids": seeds,
            "ex_cm_per_seed": [r["ex_cm"] for r in rows], "eb1_deg_per_seed": [r["eb1_deg"] for r in rows],
            "crashes_per_seed": [r["crashes"] for r in rows], "smoothness": float(np.mean([r["smoothness"] for r in rows])),
            "recipe": recipes[method], "wall_h_per_seed": [walls[(method, s)] for s in seeds], "cpu_h_per_seed": [cpus[(method, s)] for s in seeds],
        })
    return out


def _run_dir(result: dict, run_root: Path) -> Path:
    return run_root / run_name(result["method"], result["seed"], result.get("arm"))


def geometric_result(ev: Evaluation) -> tuple[dict, dict]:
    """The geometric controller's result record and trajectories through the same protocol."""
    env = QuadrotorVecEnv("sarl", 1)
    try:
        controller = GeometricController(env)
    finally:
        env.close()
    rows, trajectories = evaluate_policy_protocol(controller, "sarl", ev, record=True)
    return {"method": "geometric", "seed": 0, "train_steps": 0, "protocol": {which: rows for which, _ in MODELS}}, trajectories


CONDITIONS = (("ode", 30), ("ode", 150), ("pybullet", 30), ("pybullet", 150))
# the models of a run that go through the protocol, and the table each one's rows go to
MODELS = (("final", "table.json"), ("best", "table_best.json"), ("best_protocol", "table_best_protocol.json"))


def _cells(rows: list[dict]) -> dict[tuple[str, str, int], dict]:
    return {(r["method"], r["physics"], r["yaw0_deg"]): r for r in rows}


def markdown_table(rows: list[dict]) -> str:
    """The paper's Table II layout: a line per method (ours, then the paper's) and our crashes."""
    cells = _cells(rows)
    head = " | ".join(f"{'training env' if p == 'ode' else 'PyBullet'} {y}°: ē_x | ē_b1" for p, y in CONDITIONS)
    lines = [f"| method | | {head} | crashes (per condition) | seeds |", "|---|---|" + "---|---|" * len(CONDITIONS) + "---|---|"]
    for method in METHOD_ORDER:
        ours = [cells.get((method, p, y)) for p, y in CONDITIONS]
        if not any(ours):
            continue
        values = " | ".join("– | –" if r is None else f"{r['ex_cm']:.2f} | {r['eb1_deg']:.2f}" for r in ours)
        crashes = ", ".join("–" if r is None else f"{r['crashes']}/{r['n_starts']}" for r in ours)
        seeds = max(r["seeds"] for r in ours if r)
        lines.append(f"| {method.upper() if method != 'geometric' else 'geometric'} | ours | {values} | {crashes} | {seeds} |")
        if method in PAPER_TABLE:
            paper = [PAPER_TABLE[method][c] for c in CONDITIONS]
            values = " | ".join("crashed | crashed" if v is None else f"{v[0]:.2f} | {v[1]:.2f}" for v in paper)
            lines.append(f"| | paper | {values} | | 5 |")
    return "\n".join(lines)


def seed_statistics(rows: list[dict], reps: int = 2000, seed: int = 0) -> list[dict]:
    """Per (method, physics, psi0) row of two seeds or more, ē_x and ē_b1 over its seeds: the mean and
    the IQM with rliable's stratified-bootstrap 95 % intervals, and the range.

    :param rows: :func:`table_rows`' rows.
    :param reps: bootstrap replications.
    :param seed: the bootstrap's seed (each row and metric draws its own stream from it).
    """
    out = []
    for i, r in enumerate(r for r in rows if len(r.get("ex_cm_per_seed", [])) >= MIN_RUNS):
        stats = {}
        for j, key in enumerate(("ex_cm", "eb1_deg")):
            values = np.asarray(r[f"{key}_per_seed"], dtype=float)
            stats[key] = {**mean_and_iqm(values, reps, seed + 2 * i + j), "min": float(values.min()), "max": float(values.max())}
        out.append({"method": r["method"], "physics": r["physics"], "yaw0_deg": r["yaw0_deg"], "seeds": r["seed_ids"], **stats})
    return out


def markdown_seed_statistics(stats: list[dict]) -> str:
    """The over-seeds table: a line per method and condition."""
    def cell(x: dict) -> str:
        return (f"{x['mean']:.2f} [{x['mean_ci'][0]:.2f}, {x['mean_ci'][1]:.2f}] | {x['iqm']:.2f} [{x['iqm_ci'][0]:.2f}, {x['iqm_ci'][1]:.2f}] | "
                f"{x['min']:.2f} – {x['max']:.2f}")

    lines = ["| method | condition | seeds | ē_x mean [95% CI] | ē_x IQM [95% CI] | ē_x range | ē_b1 mean [95% CI] | ē_b1 IQM [95% CI] | ē_b1 range |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in stats:
        where = f"{'training env' if r['physics'] == 'ode' else 'PyBullet'} {r['yaw0_deg']}°"
        lines.append(f"| {r['method'].upper()} | {where} | {', '.join(map(str, r['seeds']))} | {cell(r['ex_cm'])} | {cell(r['eb1_deg'])} |")
    return "\n".join(lines)


def seed_statistics_section(rows: list[dict]) -> str:
    """table.md's over-seeds section: the table, or why it is not there (one seed a row, or no rliable)."""
    if not any(len(r.get("ex_cm_per_seed", [])) >= MIN_RUNS for r in rows):
        return ""
    try:
        stats = seed_statistics(rows)
    except ImportError:
        return "\n\nOver the seeds: `pip install -e \".[stats]\"` (rliable) adds the means' and IQMs' intervals here."
    return ("\n\nOver the seeds (final ē_x [cm] and ē_b1 [deg] of each seed; the mean and the interquartile mean with 95 % "
            "stratified-bootstrap intervals, rliable, 2000 replications, seed 0; the range):\n\n" + markdown_seed_statistics(stats))


TARGET_STEPS = 300_000  # a fifth of the paper's 1.5M
EX_AIM_CM = 4.0  # the CTDE mean e_x (training env, 30 deg) aimed at: better than the paper's 5.81
WALL_AIM_H = 1.0  # hours to train one seed on the 2-core machine, two runs side by side


COLLAPSE_TOLERANCE = 0.25  # a final model more than 25 % worse than the run's best-protocol one has collapsed


def target_checks(rows: list[dict], best_protocol_rows: list[dict] | None = None) -> list[dict]:
    """The reproduction's targets, each {"target", "passed", "detail"}: e_x ordered CTDE <= DTDE < SARL,
    CTDE within the paper's errors (on the mean and on every seed), the mean under :data:`EX_AIM_CM`, no
    CTDE crash, at most a fifth of the paper's steps, no collapse and at most 1 h per seed (CPU hours
    beside); checks of what was not run are left out.

    :param rows: :func:`table_rows`' rows of the final models.
    :param best_protocol_rows: those of the best-protocol models (for the collapse check).
    """
    cells, checks = _cells(rows), []

    def check(target: str, passed: bool, detail: str) -> None:
        checks.append({"target": target, "passed": passed, "detail": detail})

    for physics, yaw0 in CONDITIONS:
        sarl, dtde, ctde = (cells.get((m, physics, yaw0)) for m in ("sarl", "dtde", "ctde"))
        if sarl and dtde and ctde:
            check(f"e_x: CTDE <= DTDE < SARL ({physics}, {yaw0} deg)", ctde["ex_cm"] <= dtde["ex_cm"] < sarl["ex_cm"],
                  f"CTDE {ctde['ex_cm']:.2f}, DTDE {dtde['ex_cm']:.2f}, SARL {sarl['ex_cm']:.2f} cm")
    ctde = [r for r in rows if r["method"] == "ctde"]
    if not ctde:
        return checks
    for physics, yaw0, where in (("ode", 30, "training env"), ("pybullet", 150, "PyBullet")):
        ex_paper, eb1_paper = PAPER_TABLE["ctde"][(physics, yaw0)]
        if row := cells.get(("ctde", physics, yaw0)):
            check(f"CTDE, {where}, {yaw0} deg: e_x <= {ex_paper} cm and e_b1 <= {eb1_paper} deg",
                  row["ex_cm"] <= ex_paper and row["eb1_deg"] <= eb1_paper, f"{row['ex_cm']:.2f} cm, {row['eb1_deg']:.2f} deg")
    if (row := cells.get(("ctde", "ode", 30))) and row.get("ex_cm_per_seed"):
        per_seed = list(zip(row["seed_ids"], row["ex_cm_per_seed"]))
        check(f"every CTDE seed: e_x (training env, 30 deg) <= {PAPER_TABLE['ctde'][('ode', 30)][0]} cm",
              all(ex <= PAPER_TABLE["ctde"][("ode", 30)][0] for _, ex in per_seed), ", ".join(f"seed {s}: {ex:.2f}" for s, ex in per_seed))
        check(f"CTDE mean e_x (training env, 30 deg) <= {EX_AIM_CM} cm (the aim)", row["ex_cm"] <= EX_AIM_CM, f"{row['ex_cm']:.2f} cm")
    crashes = sum(r["crashes"] for r in ctde)
    check("no CTDE crash in any condition", crashes == 0, f"{crashes} of {sum(r['n_starts'] for r in ctde)} starts crashed")
    steps = max(r["train_steps"] for r in ctde)
    check(f"CTDE trained at most {TARGET_STEPS} steps", steps <= TARGET_STEPS, f"{steps} steps")
    best, final = _cells(best_protocol_rows or []).get(("ctde", "ode", 30)), cells.get(("ctde", "ode", 30))
    if best and final:
        best_of = dict(zip(best["seed_ids"], best["ex_cm_per_seed"]))
        pairs = [(s, ex, best_of[s]) for s, ex in zip(final["seed_ids"], final["ex_cm_per_seed"]) if s in best_of]
        check(f"no CTDE collapse: each seed's final e_x (training env, 30 deg) within {COLLAPSE_TOLERANCE:.0%} of its best-protocol model's",
              all(ex <= (1 + COLLAPSE_TOLERANCE) * b for _, ex, b in pairs),
              ", ".join(f"seed {s}: {ex:.2f} against {b:.2f} cm ({ex / b:.2f}x)" for s, ex, b in pairs))
    if walls := ctde[0].get("wall_h_per_seed"):
        cpus = ctde[0].get("cpu_h_per_seed") or [None] * len(walls)
        check(f"CTDE trains one seed in at most {WALL_AIM_H:g} h (the aim)", max(walls) <= WALL_AIM_H,
              ", ".join(f"seed {s}: {h:.2f} h" + ("" if c is None else f" ({c:.2f} CPU h)") for s, h, c in zip(ctde[0]["seed_ids"], walls, cpus)))
    return checks


def markdown_checks(checks: list[dict]) -> str:
    return "\n".join(f"- {'met' if c['passed'] else 'missed'}: {c['target']} ({c['detail']})" for c in checks)


def write_outputs(results: list[dict], run_root: Path, out: Path, ev: Evaluation) -> dict[str, Path]:
    """Write the reproduction's outputs (with arms: each arm's in ``out/<arm>/``); their paths by name.

    :param results: the runs' result records.
    :param run_root: the runs folder.
    :param out: the output folder.
    :param ev: the evaluation settings.
    """
    geometric = geometric_result(ev)
    arm_names = sorted({r["arm"] for r in results if r.get("arm")})
    if not arm_names:
        return _write_tables(results, run_root, out, ev, *geometric)
    return {f"{arm}/{k}": v for arm in arm_names
            for k, v in _write_tables([r for r in results if r.get("arm") == arm], run_root, out / arm, ev, *geometric).items()}


def _write_tables(results: list[dict], run_root: Path, out: Path, ev: Evaluation, geometric_res: dict, geo_traj: dict) -> dict[str, Path]:
    """The tables, targets, raw runs and figures of one recipe's runs."""
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    tables = {model: table_rows([*results, geometric_res], model) for model, _ in MODELS}
    for model, fname in MODELS:
        rows = tables[model]
        if not any(r["method"] != "geometric" for r in rows):  # runs made before this model was kept
            continue
        table, md, targets = out / fname, out / fname.replace(".json", ".md"), out / fname.replace("table", "targets")
        checks = target_checks(rows, tables["best_protocol"] if model == "final" else None)  # collapse: final against best
        table.write_text(json.dumps(rows, indent=1))
        md.write_text(markdown_table(rows) + seed_statistics_section(rows) + "\n\nThe reproduction's targets:\n\n" + markdown_checks(checks) + "\n")
        targets.write_text(json.dumps(checks, indent=1))
        written.update({fname: table, md.name: md, targets.name: targets})
    written["runs.json"] = out / "runs.json"
    written["runs.json"].write_text(json.dumps([{k: v for k, v in r.items() if k != RESTORED} for r in results], indent=1))
    by_method: dict[str, list[Path]] = {}
    for r in sorted(results, key=lambda r: (METHOD_ORDER.index(r["method"]), r["seed"])):
        by_method.setdefault(r["method"].upper(), []).append(_run_dir(r, run_root))
    if by_method:
        written["learning_curves.png"] = learning_curves(by_method, out / "learning_curves.png")
    for physics in ev.physics:  # the lowest seed of each method, the same start, psi0 = max
        trajectories, lacking = {}, False
        for method in METHOD_ORDER[:-1]:
            mine = sorted((r for r in results if r["method"] == method), key=lambda r: r["seed"])
            if not mine:
                continue
            path = _run_dir(mine[0], run_root) / TRAJECTORIES
            if not path.exists():  # a run restored from published results has none
                lacking = True
                continue
            traj = json.loads(path.read_text())
            if traj.get(physics) and traj[physics]["t"]:
                trajectories[f"{method.upper()} (seed {mine[0]['seed']})"] = traj[physics]
        trajectories["geometric"] = geo_traj[physics]
        name = f"trajectories_{physics}.png"
        if lacking and (out / name).exists():  # the published figure has the flights this checkout lacks: keep it
            continue
        written[name] = trajectory_figure(
            trajectories, out / name, f"start {ev.trajectory_start}, ψ0 = {max(ev.yaw0_deg):.0f}°, {physics}")
    return written
