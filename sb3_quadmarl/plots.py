"""Figures: learning curves over seeds from zoo logs, and the paper's trajectory figure (on the Agg canvas, not pyplot).

    python -m sb3_quadmarl.plots curves -f logs --runs matd3:QuadrotorMARL-v0 caps_td3:QuadrotorSARL-v0 -o curves.png
"""

from __future__ import annotations

import argparse
import itertools
import re
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sb3_quadmarl import EPISODE_STEPS  # the envs' time limit; the reward of a step is at most 1

CRASH_RETURN = -1.0  # the lowest return: a crash at the first step (reward -crash_penalty)
CRASH_COLOR = "#c00000"

if TYPE_CHECKING:  # matplotlib is imported where a figure is drawn, not with this module
    from matplotlib.figure import Figure


def _ema(values: np.ndarray, weight: float) -> np.ndarray:
    """TensorBoard-style exponential moving average, s_t = w s_{t-1} + (1 - w) x_t."""
    out = np.empty(len(values))
    last = values[0]
    for i, v in enumerate(values):
        last = weight * last + (1.0 - weight) * v
        out[i] = last
    return out


def run_dirs(log_folder: Path, algo: str, env_id: str) -> list[Path]:
    """The zoo's run folders ``<log_folder>/<algo>/<env>_<id>`` (one per seed), in id order.

    :param log_folder: the zoo's log folder (``-f``).
    :param algo: algorithm name in the zoo.
    :param env_id: gymnasium env id.
    """
    pattern = re.compile(rf"^{re.escape(env_id)}_(\d+)$")
    found = [(int(m.group(1)), p) for p in (log_folder / algo).glob(f"{env_id}_*") if (m := pattern.match(p.name))]
    return [p for _, p in sorted(found)]


def _new_figure(width: float, height: float, rows: int = 1, cols: int = 1, **kwargs) -> tuple[Figure, np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False, **kwargs)


def _save(fig: Figure, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    return out


def _seed_curves(dirs: list[Path], weight: float) -> tuple[np.ndarray, np.ndarray]:
    """Timesteps and EMA-smoothed mean eval return per seed (seeds, evals), cut to the shortest run."""
    curves = []
    for d in dirs:
        f = d / "evaluations.npz"
        if f.exists():
            data = np.load(f)
            if len(data["timesteps"]):
                curves.append((data["timesteps"], _ema(data["results"].mean(axis=1), weight)))
    if not curves:
        raise FileNotFoundError(f"no evaluations.npz with results in {[str(d) for d in dirs]}")
    n = min(len(t) for t, _ in curves)
    return curves[0][0][:n], np.stack([c[:n] for _, c in curves])


def learning_curves(runs: dict[str, list[Path]], out: Path, weight: float = 0.8, title: str = "",
                    max_return: float = float(EPISODE_STEPS)) -> Path:
    """:func:`draw_learning_curves` written to the PNG ``out`` (the other arguments are its own); returns ``out``."""
    return _save(draw_learning_curves(runs, weight, title, max_return), out)


def draw_learning_curves(runs: dict[str, list[Path]], weight: float = 0.8, title: str = "",
                         max_return: float = float(EPISODE_STEPS)) -> Figure:
    """Eval return over training: each seed's EMA-smoothed curve (thin), their mean (thick), a 2 sigma band clipped to the returns.

    :param runs: label -> the run folders of that method (one per seed).
    :param weight: EMA weight.
    :param title: figure title (default: says what is drawn).
    :param max_return: the highest return of an eval episode (a reward of 1 at each of its steps).
    """
    fig, axes = _new_figure(7, 4.5)
    ax = axes[0, 0]
    for (label, dirs), color in zip(runs.items(), _color_cycle()):
        steps, values = _seed_curves(dirs, weight)
        for seed_curve in values:
            ax.plot(steps, seed_curve, color=color, lw=0.8, alpha=0.45)
        mean = values.mean(axis=0)
        ax.plot(steps, mean, color=color, lw=2, label=f"{label} (1 seed)" if len(values) == 1 else f"{label} (mean of {len(values)} seeds)")
        if len(values) == 1:
            continue
        band = 2 * values.std(axis=0)
        ax.fill_between(steps, np.clip(mean - band, CRASH_RETURN, max_return), np.clip(mean + band, CRASH_RETURN, max_return),
                        color=color, alpha=0.15, lw=0)
    ax.axhline(max_return, color="0.3", ls="--", lw=1, label=f"max return {max_return:g}")
    ax.set_ylim(min(CRASH_RETURN, ax.get_ylim()[0]), 1.06 * max_return)
    ax.set_xlabel("timesteps")
    ax.set_ylabel("evaluation return")
    ax.set_title(title or f"evaluation return (EMA {weight}): each seed thin; mean, 2σ band clipped to [{CRASH_RETURN:g}, {max_return:g}]",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def _color_cycle() -> Iterator[str]:
    from matplotlib import rcParams

    return itertools.cycle(rcParams["axes.prop_cycle"].by_key()["color"])


def heading_error(R: np.ndarray) -> np.ndarray:
    """e_b1 [rad] of goal-frame attitudes R (..., 3, 3): the signed angle from b1c = (I - b3 b3^T) e1 to b1 about b3.

    :param R: attitudes in the goal frame (b1d = e1), columns b1, b2, b3.
    """
    R = np.asarray(R, dtype=float)
    b1, b3 = R[..., :, 0], R[..., :, 2]
    b1c = np.array([1.0, 0.0, 0.0]) - b3[..., :1] * b3
    return np.arctan2(np.einsum("...i,...i", np.cross(b1c, b1), b3), np.einsum("...i,...i", b1c, b1))


def _tilt(R: np.ndarray) -> np.ndarray:
    """Angle between b3 and e3 [rad] of attitudes R (..., 3, 3)."""
    return np.arccos(np.clip(np.asarray(R, dtype=float)[..., 2, 2], -1.0, 1.0))


def trajectory_figure(trajectories: dict[str, dict], out: Path, title: str = "") -> Path:
    """:func:`draw_trajectories` written to the PNG ``out`` (the other arguments are its own); returns ``out``."""
    return _save(draw_trajectories(trajectories, title), out)


def draw_trajectories(trajectories: dict[str, dict], title: str = "") -> Figure:
    """One flight per method: e_x [cm] (left); |e_x| [cm], e_b1 [deg] and tilt [deg] (right); a crash ends in a red cross.

    :param trajectories: label -> a protocol trajectory (t, e_x, R, optionally e_b1 and crash_t).
    :param title: figure title (default: says what is drawn).
    """
    fig, axes = _new_figure(10, 7, 3, 2, sharex=True)
    right = (("|e_x| [cm]", lambda tr: 100 * np.linalg.norm(tr["e_x"], axis=1)),
             ("e_b1 [deg]", lambda tr: np.rad2deg(np.asarray(tr["e_b1"]) if tr.get("e_b1") else heading_error(tr["R"]))),
             ("tilt ∠(b3, e3) [deg]", lambda tr: np.rad2deg(_tilt(tr["R"]))))
    crashed_any = False
    for (label, traj), color in zip(trajectories.items(), _color_cycle()):
        t = np.asarray(traj["t"])
        if len(t) == 0:
            continue
        e_x = 100 * np.asarray(traj["e_x"])
        crash_t = traj.get("crash_t")
        name = label if crash_t is None else f"{label} (crashed at {crash_t:.2f} s)"
        series = [(axes[i, 0], e_x[:, i]) for i in range(3)] + [(axes[i, 1], fn(traj)) for i, (_, fn) in enumerate(right)]
        for k, (ax, y) in enumerate(series):
            ax.plot(t, y, color=color, label=name if k == 0 else None)
            if crash_t is not None:
                crashed_any = True
                ax.plot([t[-1]], [y[-1]], marker="x", ms=9, mew=2.5, color=CRASH_COLOR, ls="none")
                ax.axvline(crash_t, color=CRASH_COLOR, ls=":", lw=1)
    for i in range(3):
        axes[i, 0].set_ylabel(f"e_x{i + 1} [cm]")
        axes[i, 1].set_ylabel(right[i][0])
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    if crashed_any:
        axes[0, 0].plot([], [], marker="x", ms=9, mew=2.5, color=CRASH_COLOR, ls="none", label="crash")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title or "position error e_x, heading error e_b1 and tilt")
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    """``python -m sb3_quadmarl.plots curves ...`` on ``argv`` (default: ``sys.argv[1:]``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    curves = sub.add_parser("curves", help="learning curves over seeds from zoo logs")
    curves.add_argument("-f", "--log-folder", type=Path, default=Path("logs"))
    curves.add_argument("--runs", nargs="+", required=True, help="algo:env pairs, e.g. matd3:QuadrotorMARL-v0")
    curves.add_argument("--ema", type=float, default=0.8)
    curves.add_argument("--max-return", type=float, default=float(EPISODE_STEPS), help="highest eval return (episode steps x 1)")
    curves.add_argument("--title", default="", help="figure title")
    curves.add_argument("-o", "--out", type=Path, default=Path("learning_curves.png"))
    args = parser.parse_args(argv)
    runs = {}
    for spec in args.runs:
        if ":" not in spec:
            parser.error(f"--runs takes algo:env pairs, got {spec!r}")
        algo, env_id = spec.split(":", 1)
        dirs = run_dirs(args.log_folder, algo, env_id)
        if not dirs:
            parser.error(f"no runs of {algo} on {env_id} under {args.log_folder}")
        runs[f"{algo} {env_id}"] = dirs
    try:
        print(learning_curves(runs, args.out, args.ema, args.title, args.max_return))
    except FileNotFoundError as exc:
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
