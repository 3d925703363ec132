"""What closing a static position offset is worth to the translation agent's critic, by discount.

From rest at an offset d (one axis), the vehicle moves to the goal by a bang-bang tilt +theta then
-theta over T seconds (a point mass under thrust: acceleration g tan(theta), the tilt held level at
once). The translation reward (paper, DTDE r1, with this project's weights and normalization) is
summed with discount gamma over 20 s for that move and for staying put; the printed value is the
best move's gain over staying, in units of Q (rewards in [0, 1] per step), split into the offset it
removes and the tilt and velocity it costs. Body rates are left out, so the costs are a lower bound.

    python benchmarks/offset_value.py --offset-cm 20 --gammas 0.99 0.995 0.998 --k-x-abs 3
"""

from __future__ import annotations

import argparse

import numpy as np

from sb3_quadmarl.dynamics.params import QuadrotorParams
from sb3_quadmarl.envs.config import QuadrotorEnvConfig
from sb3_quadmarl.envs.rewards import RewardWeights, translation_reward

G = QuadrotorParams().g


def move(d: float, T: float, dt: float, horizon_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position error, velocity and tilt [m, m/s, rad] per step of a bang-bang move from d to 0 in T s."""
    n, N = int(round(T / dt)), int(round(horizon_s / dt))
    theta = np.arctan(4 * d / (G * T**2))
    t = np.arange(n) * dt
    acc = np.where(t < T / 2, -1.0, 1.0) * G * np.tan(theta)
    v = np.cumsum(acc) * dt
    x = d + np.cumsum(v) * dt
    pad = np.zeros(N - n)
    return np.concatenate([x, pad]), np.concatenate([v, pad]), np.concatenate([np.full(n, theta), pad])


def penalty(cfg: QuadrotorEnvConfig, w: RewardWeights, e_x: np.ndarray, e_v: np.ndarray, tilt: np.ndarray) -> dict[str, np.ndarray]:
    """Each term of r1's normalized penalty per step (weights ``w``, the observation scales of ``cfg``)."""
    fx, fv, fb3 = e_x / cfg.x_lim, e_v / cfg.v_lim, tilt / np.pi  # the features' scales (docs/envs.md)
    return {
        "offset": (w.quadratic["e_x"] * fx**2 + w.linear.get("e_x", 0.0) * np.abs(fx)) / w.worst,
        "velocity": w.quadratic["e_v"] * fv**2 / w.worst,
        "tilt": w.linear["e_b3"] * np.abs(fb3) / w.worst,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--offset-cm", type=float, default=20.0)
    parser.add_argument("--gammas", type=float, nargs="+", default=[0.99, 0.995, 0.998])
    parser.add_argument("--k-x-abs", type=float, default=3.0)
    args = parser.parse_args()
    cfg = QuadrotorEnvConfig(k_x_abs=args.k_x_abs)
    w = translation_reward(cfg)
    d, dt, horizon = args.offset_cm / 100, cfg.dt, 20.0
    N = int(round(horizon / dt))
    stay_offset = penalty(cfg, w, np.full(N, d), np.zeros(N), np.zeros(N))["offset"]
    print(f"offset {args.offset_cm:g} cm, k_x_abs {args.k_x_abs:g}, translation reward weights of QuadrotorEnvConfig")
    for gamma in args.gammas:
        disc = gamma ** np.arange(N)
        best = None
        for T in np.arange(0.3, 6.0, 0.05):
            e_x, e_v, tilt = move(d, T, dt, horizon)
            p = penalty(cfg, w, e_x, e_v, tilt)
            gain = float(np.sum(disc * (stay_offset - p["offset"])))
            cost_tilt, cost_v = float(np.sum(disc * p["tilt"])), float(np.sum(disc * p["velocity"]))
            net = gain - cost_tilt - cost_v
            if best is None or net > best[0]:
                best = (net, T, gain, cost_tilt, cost_v, np.degrees(tilt[0]))
        net, T, gain, ct, cv, tilt_deg = best
        print(f"gamma {gamma:g} (horizon {dt / (1 - gamma):.2f} s): best move T {T:.2f} s, tilt {tilt_deg:.1f} deg; "
              f"worth {net:.2f} in Q = offset removed {gain:.2f} - tilt {ct:.2f} - velocity {cv:.2f}; "
              f"staying costs {float(np.sum(disc * stay_offset)):.2f}")


if __name__ == "__main__":
    main()
