"""Figures: learning curves over seeds from zoo logs, and the paper's trajectory figure.

    python -m sb3_quadmarl.plots curves -f logs --runs matd3:QuadrotorMARL-v0 caps_td3:QuadrotorSARL-v0 -o curves.png
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sb3_quadmarl.dynamics.so3 import vee  # noqa: E402


def ema(values: np.ndarray, weight: float = 0.8) -> np.ndarray:
    """TensorBoard-style exponential moving average, s_t = w s_{t-1} + (1 - w) x_t."""
    out = np.empty(len(values))
    last = values[0]
    for i, v in enumerate(values):
        last = weight * last + (1.0 - weight) * v
        out[i] = last
    return out


def run_dirs(log_folder: Path, algo: str, env_id: str) -> list[Path]:
    """The zoo's run folders <log_folder>/<algo>/<env>_<id> (one per seed), in id order."""
    pattern = re.compile(rf"^{re.escape(env_id)}_(\d+)$")
    found = [(int(m.group(1)), p) for p in (log_folder / algo).glob(f"{env_id}_*") if (m := pattern.match(p.name))]
    return [p for _, p in sorted(found)]


def learning_curves(runs: dict[str, list[Path]], out: Path, weight: float = 0.8, title: str = "") -> Path:
    """Mean eval return over seeds with a 2 sigma band, each seed EMA-smoothed (paper: 0.8)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, dirs in runs.items():
        curves = []
        for d in dirs:
            f = d / "evaluations.npz"
            if f.exists():
                data = np.load(f)
                curves.append((data["timesteps"], ema(data["results"].mean(axis=1), weight)))
        if not curves:
            raise FileNotFoundError(f"no evaluations.npz for {label} in {[str(d) for d in dirs]}")
        n = min(len(t) for t, _ in curves)
        steps = curves[0][0][:n]
        values = np.stack([c[:n] for _, c in curves])
        mean, std = values.mean(axis=0), values.std(axis=0)
        ax.plot(steps, mean, label=f"{label} ({len(curves)} seeds)")
        ax.fill_between(steps, mean - 2 * std, mean + 2 * std, alpha=0.2)
    ax.set_xlabel("timesteps")
    ax.set_ylabel("evaluation return")
    ax.set_title(title or f"learning curves (EMA {weight}, mean and 2 sigma over seeds)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def attitude_error(R: np.ndarray) -> np.ndarray:
    """e_R = 1/2 (R_d^T R - R^T R_d)^vee with R_d = I: the goal-frame attitude of a hover at b1d."""
    R = np.asarray(R)
    return 0.5 * vee(R - np.swapaxes(R, -1, -2))


def trajectory_figure(trajectories: dict[str, dict], out: Path, title: str = "") -> Path:
    """e_x(t) (left) and e_R(t) (right), one colour per method, as the paper's trajectory figure."""
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for (label, traj), color in zip(trajectories.items(), plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        t = np.asarray(traj["t"])
        e_x, e_R = np.asarray(traj["e_x"]), attitude_error(traj["R"])
        for i in range(3):
            axes[i, 0].plot(t, e_x[:, i], color=color, label=label if i == 0 else None)
            axes[i, 1].plot(t, e_R[:, i], color=color)
            axes[i, 0].set_ylabel(f"e_x{i + 1} [m]")
            axes[i, 1].set_ylabel(f"e_R{i + 1}")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.suptitle(title or "position error e_x and attitude error e_R")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    curves = sub.add_parser("curves", help="learning curves over seeds from zoo logs")
    curves.add_argument("-f", "--log-folder", type=Path, default=Path("logs"))
    curves.add_argument("--runs", nargs="+", required=True, help="algo:env pairs, e.g. matd3:QuadrotorMARL-v0")
    curves.add_argument("--ema", type=float, default=0.8)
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
    print(learning_curves(runs, args.out, args.ema))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
