"""n-step returns over a replay buffer's storage, cut as SB3's ``NStepReplayBuffer`` cuts them."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer


class NStepWindow(NamedTuple):
    """:param indices: (B, n) storage rows. :param weights: (B, n) gamma^j inside the window, 0
    after it ((B, n, A) with one discount per agent). :param last: (B,) the row of its last
    transition. :param discounts: (B, 1) gamma^k of the bootstrap ((B, A) per agent)."""

    indices: np.ndarray
    weights: np.ndarray
    last: np.ndarray
    discounts: np.ndarray


def n_step_window(buffer: ReplayBuffer, batch_inds: np.ndarray, env_indices: np.ndarray, n_steps: int,
                  gamma: float | np.ndarray) -> NStepWindow:
    """The n-step window of each sampled transition; ``gamma`` one discount or one per agent (A,)."""
    steps = np.arange(n_steps).reshape(1, -1)
    indices = (batch_inds[:, None] + steps) % buffer.buffer_size
    column = env_indices[:, None]
    ended = np.logical_or(buffer.dones[indices, column], buffer.timeouts[indices, column])
    ended |= indices == (buffer.pos - 1) % buffer.buffer_size  # what follows the newest one is not its episode yet
    length = np.where(ended.any(axis=1), ended.argmax(axis=1), n_steps - 1)  # offset of the window's last transition
    inside = steps <= length[:, None]
    if np.ndim(gamma):  # one discount per agent: a column each
        gamma = np.asarray(gamma, dtype=np.float32)
        weights = gamma ** np.arange(n_steps, dtype=np.float32).reshape(1, -1, 1) * inside[..., None]
    else:
        weights = gamma ** np.arange(n_steps, dtype=np.float32).reshape(1, -1) * inside
    discounts = gamma ** inside.sum(axis=1, keepdims=True).astype(np.float32)
    return NStepWindow(indices, weights, (batch_inds + length) % buffer.buffer_size, discounts)


def n_step_return(rewards: np.ndarray, window: NStepWindow) -> np.ndarray:
    """sum_j gamma^j r_{t+j} over the window: (B, n) rewards give (B, 1), (B, n, A) give (B, A)."""
    if rewards.ndim == 2:
        return (rewards * window.weights).sum(axis=1, keepdims=True)
    weights = window.weights if window.weights.ndim == 3 else window.weights[..., None]
    return (rewards * weights).sum(axis=1)
