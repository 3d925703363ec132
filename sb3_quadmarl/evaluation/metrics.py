"""Action smoothness figures."""

from __future__ import annotations

import numpy as np


def caps_smoothness(actions: np.ndarray, sample_rate: float) -> float:
    """Frequency-weighted spectral amplitude Sm = 2/(n f_s) sum_i M_i f_i (Mysore et al. 2021).

    ``actions``: (T, ...) one episode of actions in [-1, 1]; lower is smoother. M_i is the
    single-sided amplitude spectrum of each action channel, n the number of frequency bins;
    channels are averaged.
    """
    a = np.asarray(actions, dtype=float).reshape(len(actions), -1)
    if len(a) < 2:
        return 0.0
    amplitude = 2.0 * np.abs(np.fft.rfft(a, axis=0)) / len(a)
    freqs = np.fft.rfftfreq(len(a), d=1.0 / sample_rate)
    n = len(freqs)
    return float(np.mean(2.0 / (n * sample_rate) * (amplitude * freqs[:, None]).sum(axis=0)))
