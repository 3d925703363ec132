"""The statistics of a study's arms against its baseline (benchmarks/compare_arms.py): per-run metrics
from the result records, rliable's stratified-bootstrap intervals of each arm's mean and interquartile
mean (IQM), and the probability that the baseline beats an arm. Every metric is lower-is-better.

rliable is the ``stats`` extra, imported on first use (:func:`rliable_modules`), not with this module.
"""

from __future__ import annotations

import json
import re
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_quadmarl.experiments.runs import RESULT

CONFIDENCE = 0.95
MIN_RUNS = 2  # a bootstrap of one run resamples that run alone: its "interval" is a point


class CompareError(ValueError):
    """An input the comparison cannot use (its message is one line, for the script's error)."""


@dataclass(frozen=True)
class Metric:
    """One lower-is-better number per run, read from its protocol rows or from the record itself.

    :param name: its key in the outputs.
    :param label: what it is and under which condition, for the tables.
    :param field: the protocol row's field (``ex_cm``, ``eb1_deg``, ``crashes``), or with ``per_run``
        the record's (``cpu_s``).
    :param physics: the backend of the row (None: summed over every row of the run).
    :param yaw0_deg: the initial heading error of the row (None: summed over every row).
    :param per_run: the value is the record's ``field``, whatever the model (divided by ``scale``).
    :param scale: the record's value is divided by this (seconds to hours: 3600).
    """

    name: str
    label: str
    field: str
    physics: str | None = None
    yaw0_deg: float | None = None
    per_run: bool = False
    scale: float = 1.0

    def of(self, protocol: dict[str, list[dict]], result: dict | None = None) -> float | None:
        """The run's value from one model's protocol ({physics: rows}) or from its record; None where the
        run lacks the condition or the field.

        :param protocol: ``result["protocol"][model]``.
        :param result: the run's record (for a ``per_run`` metric).
        """
        if self.per_run:
            value = (result or {}).get(self.field)
            return None if value is None else float(value) / self.scale
        if self.physics is None:
            return float(sum(row[self.field] for rows in protocol.values() for row in rows))
        rows = [r for r in protocol.get(self.physics, []) if float(r["yaw0_deg"]) == self.yaw0_deg]
        return float(rows[0][self.field]) if rows else None


METRICS = (
    Metric("ex_ode_30", "ē_x (cm), training env (ode), ψ0 = 30°", "ex_cm", "ode", 30.0),
    Metric("eb1_ode_30", "ē_b1 (deg), training env (ode), ψ0 = 30°", "eb1_deg", "ode", 30.0),
    Metric("ex_pybullet_150", "ē_x (cm), PyBullet (realistic preset), ψ0 = 150°", "ex_cm", "pybullet", 150.0),
    Metric("eb1_pybullet_150", "ē_b1 (deg), PyBullet (realistic preset), ψ0 = 150°", "eb1_deg", "pybullet", 150.0),
    Metric("crashes", "crashes, summed over every condition of the run (each physics and ψ0)", "crashes"),
    Metric("cpu_h", "CPU hours of the run's training (its process CPU time, one torch thread)", "cpu_s", per_run=True, scale=3600.0),
)
MAIN = ("ex_ode_30", "eb1_pybullet_150")  # an arm whose mean interval overlaps the recipe's in one of them gets more seeds


def rliable_modules() -> tuple[Any, Any]:
    """rliable's ``library`` and ``metrics``, imported here on first use (the ``stats`` extra)."""
    try:
        from rliable import library, metrics
    except ImportError as exc:
        raise ImportError(f'the arm comparison needs rliable: pip install -e ".[stats]" ({exc})') from exc
    except TypeError as exc:  # rliable 1.2 pins arch < 8, whose import fails under pandas >= 3
        raise ImportError(f'rliable does not import here (arch < 8 under pandas >= 3): pip install -e ".[stats]" pins pandas < 3 ({exc})') from exc
    return library, metrics


def arm_of(result: dict) -> str:
    """The arm a result record belongs to: its ``arm``, else its recipe (a run of a plan without arms).

    :param result: a result record.
    """
    return result.get("arm") or result.get("recipe") or "paper"


def read_runs_dir(runs_dir: Path, method: str = "ctde") -> list[dict]:
    """Every ``<runs_dir>/<arm>/<method>_seed<k>/result.json``, its ``arm`` the folder it lies in.

    :param runs_dir: the runs folder of benchmarks/reproduce.py with a plan of arms.
    :param method: the method whose runs to read.
    """
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise CompareError(f"--runs-dir {runs_dir} does not exist" if not runs_dir.exists() else f"--runs-dir {runs_dir} is not a folder")
    pattern = re.compile(rf"{re.escape(method)}_seed\d+")
    paths = sorted(p for p in runs_dir.glob(f"*/{method}_seed*/{RESULT}") if pattern.fullmatch(p.parent.name))
    if not paths:
        raise CompareError(f"no <arm>/{method}_seed<k>/{RESULT} under {runs_dir}")
    return [{**json.loads(p.read_text()), "arm": p.parent.parent.name} for p in paths]


def read_runs_json(path: Path, method: str = "ctde") -> list[dict]:
    """The records of ``method`` in a published ``runs.json`` (a list of result records).

    :param path: the file.
    :param method: the method whose runs to keep.
    """
    path = Path(path)
    if not path.is_file():
        raise CompareError(f"--runs-json {path} does not exist")
    records = json.loads(path.read_text())
    if not isinstance(records, list) or not all(isinstance(r, dict) and "protocol" in r for r in records):
        raise CompareError(f"--runs-json {path} is not a list of result records")
    mine = [r for r in records if r.get("method") == method]
    if not mine:
        raise CompareError(f"--runs-json {path} has no {method} run (it has {sorted({str(r.get('method')) for r in records})})")
    return mine


@dataclass
class ArmScores:
    """One arm's runs: their seeds and each metric's values (a run lacking a condition is left out of that metric).

    :param arm: the arm's name.
    :param seeds: the seeds of its runs with the model's protocol.
    :param values: metric name -> (seed, value) per run.
    """

    arm: str
    seeds: list[int]
    values: dict[str, list[tuple[int, float]]]


def scores_by_arm(results: list[dict], model: str = "final") -> dict[str, ArmScores]:
    """Group the records by arm and read every metric of the ``model``'s protocol, runs in seed order.

    :param results: result records (``arm_of`` names their arm).
    :param model: which model's protocol (``final``, ``best``, ``best_protocol``).
    """
    out: dict[str, ArmScores] = {}
    seen: set[tuple[str, int]] = set()
    for res in sorted(results, key=lambda r: (arm_of(r), r["seed"])):
        arm, seed = arm_of(res), int(res["seed"])
        if (arm, seed) in seen:
            raise CompareError(f"two records of arm {arm!r}, seed {seed}")
        seen.add((arm, seed))
        protocol = res.get("protocol", {}).get(model)
        scores = out.setdefault(arm, ArmScores(arm, [], {m.name: [] for m in METRICS}))
        if not protocol:
            continue
        scores.seeds.append(seed)
        for metric in METRICS:
            if (value := metric.of(protocol, res)) is not None:
                scores.values[metric.name].append((seed, value))
    if not any(s.seeds for s in out.values()):
        raise CompareError(f"no run has a {model!r} model in its protocol")
    return out


def _stream(seed: int, *names: str) -> int:
    """A seed of its own for each bootstrap, from ``seed`` and the names (not the order of the calls)."""
    return int(np.random.SeedSequence([seed, *(zlib.crc32(n.encode()) for n in names)]).generate_state(1)[0])


@contextmanager
def global_numpy_seed(seed: int) -> Iterator[None]:
    """numpy's global RNG seeded for the block and restored after it: rliable's stratified bootstraps
    draw their indices with ``np.random.choice`` whatever ``random_state`` they are given.

    :param seed: the seed.
    """
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def mean_and_iqm(values: np.ndarray, reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """The mean and IQM of one metric's runs (rliable's aggregates of a one-task score matrix) and their
    stratified-bootstrap percentile intervals (None under two runs).

    :param values: one value per run.
    :param reps: bootstrap replications.
    :param seed: the bootstrap's seed.
    """
    library, metrics = rliable_modules()
    scores = np.asarray(values, dtype=float).reshape(-1, 1)

    def aggregates(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_mean(x), metrics.aggregate_iqm(x)])

    if len(scores) < MIN_RUNS:
        mean, iqm = aggregates(scores)
        return {"mean": float(mean), "iqm": float(iqm), "mean_ci": None, "iqm_ci": None}
    with global_numpy_seed(seed):
        points, intervals = library.get_interval_estimates({"x": scores}, aggregates, reps=reps, confidence_interval_size=CONFIDENCE)
    (mean, iqm), ci = points["x"], intervals["x"]
    return {"mean": float(mean), "iqm": float(iqm), "mean_ci": ci[:, 0].tolist(), "iqm_ci": ci[:, 1].tolist()}


def probability_lower(baseline: np.ndarray, other: np.ndarray, reps: int = 2000, seed: int = 0) -> tuple[float, list[float] | None]:
    """P(baseline < other) for a lower-is-better metric: rliable's probability of improvement of the
    negated scores (ties count half), with its stratified-bootstrap interval (None under two runs either side).

    :param baseline: the baseline's value per run.
    :param other: the other arm's value per run.
    :param reps: bootstrap replications.
    :param seed: the bootstrap's seed.
    """
    library, metrics = rliable_modules()
    x, y = (-np.asarray(v, dtype=float).reshape(-1, 1) for v in (baseline, other))
    if min(len(x), len(y)) < MIN_RUNS:
        return float(metrics.probability_of_improvement(x, y)), None
    with global_numpy_seed(seed):
        points, intervals = library.get_interval_estimates({"p": [x, y]}, metrics.probability_of_improvement, reps=reps,
                                                           confidence_interval_size=CONFIDENCE)
    return float(points["p"]), np.asarray(intervals["p"], dtype=float).ravel().tolist()


def paired_delta(baseline: list[tuple[int, float]], other: list[tuple[int, float]], reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """The mean over the seeds both arms ran of (arm - baseline), with its stratified-bootstrap interval
    over those seeds (None under two): what the arm changes where the seed's own luck is held fixed.

    :param baseline: the baseline's (seed, value) pairs.
    :param other: the arm's (seed, value) pairs.
    :param reps: bootstrap replications.
    :param seed: the bootstrap's seed.
    """
    base = dict(baseline)
    seeds = [s for s, _ in other if s in base]
    if not seeds:
        return {"paired_seeds": [], "paired_delta": None, "paired_delta_ci": None}
    diffs = np.array([v - base[s] for s, v in other if s in base])
    stats = mean_and_iqm(diffs, reps, seed)
    return {"paired_seeds": seeds, "paired_delta": stats["mean"], "paired_delta_ci": stats["mean_ci"]}


def overlaps(a: list[float] | None, b: list[float] | None) -> bool | None:
    """Whether two closed intervals [lo, hi] share a point; None where either is missing.

    :param a: one interval.
    :param b: the other.
    """
    if a is None or b is None:
        return None
    return bool(a[0] <= b[1] and b[0] <= a[1])


def compare_arms(results: list[dict], baseline: str = "recipe", model: str = "final", reps: int = 2000, seed: int = 0,
                 descriptions: dict[str, str] | None = None) -> dict[str, Any]:
    """Every arm against the baseline, per metric: n, mean and IQM with intervals, range, delta of means,
    the paired delta over the seeds both ran (with its interval) and P(baseline better); the arms whose
    mean interval overlaps the baseline's in a :data:`MAIN` metric,
    and those with too few runs to tell (the baseline's included). The JSON of comparison.json.

    :param results: result records (``arm_of`` names their arm).
    :param baseline: the arm the others are compared with.
    :param model: which model's protocol (``final``, ``best``, ``best_protocol``).
    :param reps: bootstrap replications.
    :param seed: the seed every bootstrap's own seed is drawn from.
    :param descriptions: arm -> what it changes (the plan's); its order is the tables' (other arms follow, sorted).
    """
    if reps < 2:
        raise CompareError(f"--reps must be >= 2, got {reps}")
    descriptions = descriptions or {}
    by_arm = scores_by_arm(results, model)
    if baseline not in by_arm:
        raise CompareError(f"no baseline arm {baseline!r} among the runs (found {sorted(by_arm)}); name another with --baseline")
    order = [a for a in descriptions if a in by_arm] + sorted(set(by_arm) - set(descriptions))
    order = [baseline] + [a for a in order if a != baseline]
    table: dict[str, Any] = {}
    for metric in METRICS:
        base_values = np.array([v for _, v in by_arm[baseline].values[metric.name]])
        rows = []
        for arm in order:
            pairs = by_arm[arm].values[metric.name]
            if not pairs:
                continue
            values = np.array([v for _, v in pairs])
            row = {"arm": arm, "description": descriptions.get(arm, ""), "n": len(values), "seeds": [s for s, _ in pairs],
                   "values": values.tolist(), **mean_and_iqm(values, reps, _stream(seed, metric.name, arm)),
                   "min": float(values.min()), "max": float(values.max())}
            rows.append(row)
        base = rows[0] if rows and rows[0]["arm"] == baseline else None
        for row in rows:
            is_other = base is not None and row["arm"] != baseline
            row["delta_mean"] = row["mean"] - base["mean"] if base is not None else None
            p, p_ci = (probability_lower(base_values, np.array(row["values"]), reps, _stream(seed, metric.name, row["arm"], "P"))
                       if is_other else (None, None))
            row["p_baseline_better"], row["p_baseline_better_ci"] = p, p_ci
            row["overlaps_baseline"] = overlaps(row["mean_ci"], base["mean_ci"]) if is_other else None
            row.update(paired_delta(by_arm[baseline].values[metric.name], by_arm[row["arm"]].values[metric.name], reps,
                                    _stream(seed, metric.name, row["arm"], "paired")) if is_other
                       else {"paired_seeds": [], "paired_delta": None, "paired_delta_ci": None})
        table[metric.name] = {"label": metric.label, "arms": rows}
    others = [a for a in order if a != baseline]
    overlapping = {name: [r["arm"] for r in table[name]["arms"] if r["overlaps_baseline"]] for name in MAIN}
    undecided = sorted({arm for name in MAIN for arm in [baseline, *others]
                        if len(by_arm[arm].values[name]) < MIN_RUNS}, key=order.index)
    return {
        "baseline": baseline, "model": model, "reps": reps, "seed": seed, "confidence": CONFIDENCE,
        "lower_is_better": True, "metrics": table, "overlapping": overlapping,
        "more_seeds": [a for a in others if any(a in overlapping[name] for name in MAIN)], "undecided": undecided,
    }


def _number(x: float | None, digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _with_ci(x: float, ci: list[float] | None) -> str:
    return _number(x) if ci is None else f"{_number(x)} [{_number(ci[0])}, {_number(ci[1])}]"


def _paired(r: dict[str, Any]) -> str:
    """A row's paired delta, its interval where it has one, and its number of seeds: ``+1.00 [+0.50, +1.50] (3)``."""
    ci = r["paired_delta_ci"]
    return f"{r['paired_delta']:+.2f}" + ("" if ci is None else f" [{ci[0]:+.2f}, {ci[1]:+.2f}]") + f" ({len(r['paired_seeds'])})"


SUMMARY = {"ex_ode_30": "ē_x ODE 30° (cm)", "eb1_ode_30": "ē_b1 ODE 30° (deg)",  # the summary's metrics and their headers
           "eb1_pybullet_150": "ē_b1 PyBullet 150° (deg)", "cpu_h": "CPU h"}
BLOCK = ("<!-- leave-one-out: start (benchmarks/compare_arms.py --ablation writes between these lines) -->",
         "<!-- leave-one-out: end -->")


def summary_markdown(comparison: dict[str, Any]) -> str:
    """One row per arm: its seeds, and per :data:`SUMMARY` metric the mean with its interval and the paired
    delta against the baseline with its; the crashes summed over its runs (the ablation summary's rows).

    :param comparison: what :func:`compare_arms` returns.
    """
    base, metrics = comparison["baseline"], comparison["metrics"]
    rows = {r["arm"]: {} for r in metrics["crashes"]["arms"]}
    for name in (*SUMMARY, "crashes"):
        for r in metrics[name]["arms"]:
            rows.setdefault(r["arm"], {})[name] = r
    head = " | ".join(f"{header}: mean [CI]; paired Δ [CI] (seeds)" for header in SUMMARY.values())
    lines = [f"| arm | what it reverts | seeds | {head} | crashes |", "|---|---|---|" + "---|" * len(SUMMARY) + "---|"]
    for arm, cells in rows.items():
        first = next(iter(cells.values()))
        out = [f"`{arm}`", first["description"].replace("|", "\\|"), ", ".join(map(str, first["seeds"]))]
        for m in SUMMARY:
            r = cells.get(m)
            if r is None:
                out.append("–")
                continue
            out.append(_with_ci(r["mean"], r["mean_ci"]) + ("" if r["paired_delta"] is None else "; " + _paired(r)))
        crashes = cells.get("crashes")
        out.append("–" if crashes is None else f"{sum(crashes['values']):.0f}")
        lines.append("| " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def replace_block(text: str, table: str) -> str:
    """``text`` with the lines between the :data:`BLOCK` markers replaced by ``table``.

    :param text: a markdown file's text holding both markers once, in order.
    :param table: what goes between them.
    """
    start, end = (text.find(marker) for marker in BLOCK)
    if start < 0 or end < start or text.count(BLOCK[0]) != 1 or text.count(BLOCK[1]) != 1:
        raise CompareError(f"the file needs the lines {BLOCK[0]!r} and {BLOCK[1]!r}, once each and in that order")
    return text[: start + len(BLOCK[0])] + "\n" + table + text[end:]


def markdown(comparison: dict[str, Any]) -> str:
    """comparison.md: one table per metric and the arms that get more seeds.

    :param comparison: what :func:`compare_arms` returns.
    """
    base, pct = comparison["baseline"], f"{comparison['confidence']:.0%}"
    lines = [f"# The arms against `{base}`", "",
             f"Model: {comparison['model']}. Every metric is lower-is-better. Intervals: {pct} stratified-bootstrap percentile "
             f"intervals (rliable, {comparison['reps']} replications, seed {comparison['seed']}); none under {MIN_RUNS} runs. "
             f"IQM: the mean of the middle half of the runs (scipy's trim_mean at 25 %; the mean itself under 4 runs). "
             f"Δ mean: the arm's mean minus `{base}`'s (+: the arm is worse). Paired Δ: the mean over the seeds both ran "
             f"of the arm's value minus `{base}`'s on the same seed (the same initial weights and warm-up), its interval "
             f"bootstrapped over those seeds, their number in brackets. P({base} better): the probability that a run "
             f"of `{base}` has the lower value than a run of the arm (ties count half).", "",
             "## Summary", "", summary_markdown(comparison)]
    for name, block in comparison["metrics"].items():
        lines += [f"## {name}: {block['label']}", "",
                  f"| arm | description | n | mean [{pct} CI] | IQM [{pct} CI] | range | Δ mean vs {base} | paired Δ [{pct} CI] (seeds) "
                  f"| P({base} better) [{pct} CI] |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in block["arms"]:
            p = "–" if r["p_baseline_better"] is None else _with_ci(r["p_baseline_better"], r["p_baseline_better_ci"])
            delta = "–" if r["delta_mean"] is None or r["arm"] == base else f"{r['delta_mean']:+.2f}"
            description = r["description"].replace("|", "\\|")  # a bar would end the cell
            paired = "–" if r["paired_delta"] is None else _paired(r)
            lines.append(f"| {r['arm']} | {description} | {r['n']} | {_with_ci(r['mean'], r['mean_ci'])} | "
                         f"{_with_ci(r['iqm'], r['iqm_ci'])} | {_number(r['min'])} – {_number(r['max'])} | {delta} | {paired} | {p} |")
        lines.append("")
    lines += [f"## Arms whose mean interval overlaps `{base}`'s", ""]
    for name in MAIN:
        lines.append(f"- {name}: {', '.join(comparison['overlapping'][name]) or 'none'}")
    if comparison["undecided"]:
        lines.append(f"- fewer than {MIN_RUNS} runs in a main metric (no interval, so no verdict): {', '.join(comparison['undecided'])}")
    return "\n".join(lines) + "\n"


def interval_figure(comparison: dict[str, Any], path: Path, metric_names: tuple[str, ...] = MAIN) -> Path | None:
    """intervals.png: rliable's interval plot of the mean and IQM of each arm with intervals, per metric
    (None, nothing written, where no arm has them).

    :param comparison: what :func:`compare_arms` returns.
    :param path: the PNG to write.
    :param metric_names: the metrics to draw, a mean panel and an IQM panel each.
    """
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    blocks = {name: {r["arm"]: r for r in comparison["metrics"][name]["arms"]} for name in metric_names}
    arms = [a for a in blocks[metric_names[0]] if all(blocks[n].get(a, {}).get("mean_ci") for n in metric_names)]
    if not arms:
        return None
    points = {a: np.array([blocks[n][a][k] for n in metric_names for k in ("mean", "iqm")]) for a in arms}
    intervals = {a: np.array([blocks[n][a][f"{k}_ci"] for n in metric_names for k in ("mean", "iqm")]).T for a in arms}
    titles = [f"{n}: {'mean' if k == 'mean' else 'IQM'}" for n in metric_names for k in ("mean", "iqm")]
    height = max(0.5 * len(arms), 1.8)  # inches: room for the x label under few arms
    fig, _ = plot_utils.plot_interval_estimates(points, intervals, titles, algorithms=arms[::-1], row_height=height / len(arms),
                                                xlabel_y_coordinate=-0.5 / height,  # below the tick labels (~0.4 in)
                                                xlabel=f"lower is better ({comparison['confidence']:.0%} intervals; ē_x in cm, ē_b1 in deg)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path
