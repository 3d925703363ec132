"""Figures a reader of the paper can trust: crashes marked, e_b1 in degrees, honest bands."""

import gymnasium as gym
import numpy as np
import pytest
from matplotlib.collections import PolyCollection

from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.dynamics.so3 import rotation_z
from sb3_quadmarl.evaluation import ProtocolConfig, run_protocol
from sb3_quadmarl.plots import CRASH_COLOR, draw_learning_curves, draw_trajectories, heading_error


def _run(folder, returns, steps=(1000, 2000, 3000, 4000)):
    """A zoo run folder with its evaluations.npz (the keys EvalCallback writes)."""
    folder.mkdir(parents=True)
    results = np.array(returns, dtype=float)[:, None].repeat(3, axis=1)
    np.savez(folder / "evaluations.npz", timesteps=np.array(steps), results=results, ep_lengths=np.full_like(results, 2000))
    return folder


def _ax_of(fig, ylabel):
    return next(ax for ax in fig.axes if ax.get_ylabel() == ylabel)


def test_a_single_seed_is_labelled_and_has_no_band(tmp_path):
    fig = draw_learning_curves({"CTDE": [_run(tmp_path / "a", [50, 900, 1500, 1800])]})
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert "CTDE (1 seed)" in labels and not any(isinstance(c, PolyCollection) for c in ax.collections)
    assert "2σ" not in " ".join(labels)


def test_seed_band_is_clipped_to_the_possible_returns_and_the_maximum_is_on_the_axis(tmp_path):
    runs = [_run(tmp_path / "a", [0, 100, 1990, 2000]), _run(tmp_path / "b", [0, 1900, 10, 1995])]
    fig = draw_learning_curves({"SARL": runs}, weight=0.0)
    ax = fig.axes[0]
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 1
    ys = np.concatenate([p.vertices[:, 1] for p in bands[0].get_paths()])
    assert ys.max() <= 2000 + 1e-9 and ys.min() >= -1 - 1e-9
    assert ax.get_ylim()[1] >= 2000 and any("max return 2000" in label for label in ax.get_legend_handles_labels()[1])
    assert len([line for line in ax.lines if line.get_linewidth() < 1]) == 2  # each seed drawn


def test_trajectory_figure_marks_the_crash_and_shows_e_b1_in_degrees():
    env = gym.make("QuadrotorSARL-v0")
    flown = run_protocol(GeometricController(env), "sarl", ProtocolConfig(n_starts=1, yaw0_deg=(150.0,), duration_s=0.2), record_start=0)[0]
    t = np.arange(1, 41) * 0.005
    crashed = {"t": t.tolist(), "e_x": np.outer(t, [4.0, 0.0, 0.0]).tolist(), "R": [rotation_z(np.deg2rad(150.0))] * 40, "crash_t": 0.205}
    fig = draw_trajectories({"geometric": flown.trajectory, "policy": crashed}, title="a title")
    e_b1 = _ax_of(fig, "e_b1 [deg]")
    first = e_b1.lines[0].get_ydata()
    assert abs(first[0]) == pytest.approx(150.0, abs=2.0)  # degrees, not the sine 0.5 of e_R
    crosses = [line for ax in fig.axes for line in ax.lines if line.get_marker() == "x" and line.get_color() == CRASH_COLOR and len(line.get_xdata())]
    assert len(crosses) == 6 and all(line.get_xdata()[0] == pytest.approx(t[-1]) for line in crosses)
    assert any("crashed at 0.20 s" in label for label in fig.axes[0].get_legend_handles_labels()[1])
    assert fig._suptitle.get_text() == "a title"


def test_heading_error_matches_the_env():
    env = gym.make("QuadrotorSARL-v0")
    angles = np.deg2rad([-170.0, -90.0, 0.0, 30.0, 150.0, 179.0])
    for a in angles:
        env.reset(options={"state": {"R": rotation_z(a)}})
        R_rel = env.unwrapped._core.true_err.R_rel[0]
        assert heading_error(R_rel) == pytest.approx(env.unwrapped._core.true_err.e_b1[0], abs=1e-9)
