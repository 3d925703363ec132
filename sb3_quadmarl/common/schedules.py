"""The paper's schedules: SGDR learning rate and linear noise decay, over the progress or in steps."""

from __future__ import annotations

import numpy as np
import torch as th


class SGDRSchedule:
    """SGDR (Loshchilov & Hutter 2017) as an SB3 learning-rate schedule: torch's
    ``CosineAnnealingWarmRestarts`` at the training progress or, with ``t0_updates``, at an
    optimizer's own update count.

    :param initial: learning rate at the start of each cycle (paper: 1e-4).
    :param eta_min: learning rate at the end of each cycle (paper: 1e-6).
    :param t0_fraction: length of the first cycle as a fraction of training (1.0: no restart).
    :param t_mult: growth factor of each following cycle's length.
    :param t0_updates: length of the first cycle in optimizer updates (released code: 3.5M);
        when given, ``t0_fraction`` is not used.
    """

    _TICKS = 1_000_000  # progress resolution: torch wants an integer T_0

    def __init__(self, initial: float = 1e-4, eta_min: float = 1e-6, t0_fraction: float = 1.0, t_mult: int = 1,
                 t0_updates: int | None = None) -> None:
        if not initial > eta_min >= 0:
            raise ValueError(f"SGDR needs initial > eta_min >= 0, got initial={initial}, eta_min={eta_min}")
        if not 0 < t0_fraction <= 1:
            raise ValueError(f"SGDR t0_fraction must be in (0, 1], got {t0_fraction}")
        if int(t_mult) != t_mult or t_mult < 1:
            raise ValueError(f"SGDR t_mult must be an integer >= 1, got {t_mult}")
        if t0_updates is not None and (isinstance(t0_updates, bool) or int(t0_updates) != t0_updates or t0_updates < 1):
            raise ValueError(f"SGDR t0_updates must be an integer >= 1 or None, got {t0_updates!r}")
        self.initial, self.eta_min, self.t0_fraction, self.t_mult = float(initial), float(eta_min), float(t0_fraction), int(t_mult)
        self.t0_updates = None if t0_updates is None else int(t0_updates)
        self._scheduler = None

    def _at(self, epoch: float) -> float:
        if self._scheduler is None:
            optimizer = th.optim.SGD([th.nn.Parameter(th.zeros(1))], lr=self.initial)
            t0 = self.t0_updates if self.t0_updates is not None else max(1, round(self.t0_fraction * self._TICKS))
            self._scheduler = th.optim.lr_scheduler.CosineAnnealingWarmRestarts(optimizer, T_0=t0, T_mult=self.t_mult, eta_min=self.eta_min)
        self._scheduler.step(epoch)
        return float(self._scheduler.optimizer.param_groups[0]["lr"])

    def __call__(self, progress_remaining: float) -> float:
        """The rate at a training progress (fraction mode); in update mode, at the start."""
        if self.t0_updates is not None:
            return self._at(0)
        # at progress 0 the last cycle ends, not restarts
        return self._at(min((1.0 - progress_remaining) * self._TICKS, self._TICKS - 1e-6))

    def at_update(self, n_updates: int) -> float:
        """The rate after ``n_updates`` optimizer updates (update mode only)."""
        if self.t0_updates is None:
            raise ValueError("at_update needs t0_updates; this schedule follows the training progress")
        return self._at(n_updates)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_scheduler": None}

    def __repr__(self) -> str:
        length = f"t0_updates={self.t0_updates}" if self.t0_updates is not None else f"t0_fraction={self.t0_fraction}"
        return f"SGDRSchedule(initial={self.initial}, eta_min={self.eta_min}, {length}, t_mult={self.t_mult})"


def linear_decay(start: float, end: float, progress_remaining: float) -> float:
    """Linear interpolation from ``start`` (progress 1) to ``end`` (progress 0)."""
    return end + (start - end) * progress_remaining


def noise_progress_remaining(num_timesteps: int, progress_remaining: float, decay_steps: int | None) -> float:
    """The noise decay's progress from 1 to 0: the training progress, or the env steps taken
    against ``decay_steps`` (warm-up included), held at 0 once reached."""
    if decay_steps is None:
        return progress_remaining
    return float(np.clip(1.0 - num_timesteps / decay_steps, 0.0, 1.0))
