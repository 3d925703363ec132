"""The ablation table: each arm of a plan, mean +- s.d. over its seeds, for the final and the
protocol-selected models (``ablation.json``, ``ablation.md``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sb3_quadmarl.experiments.plan import Arm

COLLAPSE_TOLERANCE = 0.25  # a final model more than 25 % worse than the run's best-protocol one has collapsed


def _cell(results: list[dict], model: str, physics: str, yaw0: int, key: str) -> list[float | None]:
    """One value per run: ``key`` of the row (physics, psi0) of ``model``, None where missing."""
    rows = [next((r for r in res["protocol"].get(model, {}).get(physics, []) if int(r["yaw0_deg"]) == yaw0), None) for res in results]
    return [None if row is None else row.get(key) for row in rows]


def _crashes(res: dict, model: str) -> int | None:
    rows = [r for rows in res["protocol"].get(model, {}).values() for r in rows]
    return int(sum(r["crashes"] for r in rows)) if rows else None


def _stats(values: list[float | None]) -> dict:
    kept = [float(v) for v in values if v is not None]
    if not kept:
        return {"mean": None, "sd": None, "per_seed": values}
    return {"mean": float(np.mean(kept)), "sd": float(np.std(kept, ddof=1)) if len(kept) > 1 else None, "per_seed": values}


def ablation_rows(results: list[dict]) -> list[dict]:
    """A row per (arm, method): seeds, hours, per model the e_x and e_b1 stats, crashes and collapsed seeds."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for res in results:
        groups.setdefault((res.get("arm") or "paper", res["method"]), []).append(res)
    rows = []
    for (arm, method), runs in sorted(groups.items()):
        runs.sort(key=lambda r: r["seed"])
        cpu_h = [None if r.get("cpu_s") is None else r["cpu_s"] / 3600.0 for r in runs]
        row = {"arm": arm, "method": method, "seeds": [r["seed"] for r in runs], "train_steps": runs[0]["train_steps"],
               "wall_h": _stats([r.get("wall_s", 0.0) / 3600.0 for r in runs]),
               "cpu_h": {**_stats([] if None in cpu_h else cpu_h), "per_seed": cpu_h}}  # a mean only over every seed
        for model in ("final", "best_protocol"):
            row[model] = {f"{key}_{physics}_{yaw0}": _stats(_cell(runs, model, physics, yaw0, key))
                          for physics, yaw0 in (("ode", 30), ("pybullet", 150)) for key in ("ex_cm", "eb1_deg")}
            row[model]["crashes"] = [_crashes(r, model) for r in runs]
        final, best = row["final"]["ex_cm_ode_30"]["per_seed"], row["best_protocol"]["ex_cm_ode_30"]["per_seed"]
        row["collapsed_seeds"] = [s for s, f, b in zip(row["seeds"], final, best) if f is not None and b is not None and f > (1 + COLLAPSE_TOLERANCE) * b]
        row["best_protocol_steps"] = [r.get("best_protocol_step") for r in runs]
        rows.append(row)
    return rows


def _fmt(stat: dict, digits: int = 1) -> str:
    if stat["mean"] is None:
        return "–"
    return f"{stat['mean']:.{digits}f}" + ("" if stat["sd"] is None else f" ± {stat['sd']:.{digits}f}")  # one seed: no spread


def _crash_text(crashes: list[int | None]) -> str:
    return "–" if all(c is None for c in crashes) else str(sum(c for c in crashes if c is not None))


def markdown_ablation(rows: list[dict], arms: list[Arm] | None = None, command: str | None = None) -> str:
    """The table, then what each arm is and the command that wrote it."""
    lines = [
        "| arm | method | seeds | final ē_x 30° [cm] | final ē_b1 30° [deg] | final ē_x PyBullet 150° | final crashes | "
        "best-protocol ē_x 30° | ē_b1 30° | ē_x PyBullet 150° | crashes | collapsed | wall h / seed | CPU h / seed |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [f"{_fmt(m['ex_cm_ode_30'], 2)} | {_fmt(m['eb1_deg_ode_30'])} | {_fmt(m['ex_cm_pybullet_150'], 2)} | {_crash_text(m['crashes'])}"
                 for m in (r["final"], r["best_protocol"])]
        lines.append(f"| {r['arm']} | {r['method'].upper()} | {len(r['seeds'])} | {cells[0]} | {cells[1]} | "
                     f"{len(r['collapsed_seeds'])} | {_fmt(r['wall_h'], 2)} | {_fmt(r['cpu_h'], 2)} |")
    if arms:
        lines += ["", "Arms:", ""] + [f"- `{a.name}`: {a.description}" for a in arms]
    if command:
        lines += ["", "Written by:", "", f"    {command}"]
    return "\n".join(lines)


def write_ablation(results: list[dict], out: Path, arms: list[Arm] | None = None, command: str | None = None) -> dict[str, Path]:
    """Write ``ablation.json`` and ``ablation.md`` into ``out``; returns their paths by name."""
    rows = ablation_rows(results)
    (out / "ablation.json").write_text(json.dumps(rows, indent=1))
    (out / "ablation.md").write_text(markdown_ablation(rows, arms, command) + "\n")
    return {name: out / name for name in ("ablation.json", "ablation.md")}
