"""The paper's training schedules as SB3 schedules: SGDR learning rate, linear noise decay."""

from __future__ import annotations

import torch as th


class SGDRSchedule:
    """SGDR (Loshchilov & Hutter 2017) as an SB3 learning-rate schedule.

    torch's ``CosineAnnealingWarmRestarts`` is evaluated at the training progress, so the
    rate follows the training budget whatever ``total_timesteps`` is.

    :param initial: learning rate at the start of each cycle (paper: 1e-4).
    :param eta_min: learning rate at the end of each cycle (paper: 1e-6).
    :param t0_fraction: length of the first cycle as a fraction of training (1.0: no restart).
    :param t_mult: growth factor of each following cycle's length.
    """

    _TICKS = 1_000_000  # progress resolution: torch wants an integer T_0

    def __init__(self, initial: float = 1e-4, eta_min: float = 1e-6, t0_fraction: float = 1.0, t_mult: int = 1) -> None:
        if not initial > eta_min >= 0:
            raise ValueError(f"SGDR needs initial > eta_min >= 0, got initial={initial}, eta_min={eta_min}")
        if not 0 < t0_fraction <= 1:
            raise ValueError(f"SGDR t0_fraction must be in (0, 1], got {t0_fraction}")
        if int(t_mult) != t_mult or t_mult < 1:
            raise ValueError(f"SGDR t_mult must be an integer >= 1, got {t_mult}")
        self.initial, self.eta_min, self.t0_fraction, self.t_mult = float(initial), float(eta_min), float(t0_fraction), int(t_mult)
        self._scheduler = None

    def _build(self) -> th.optim.lr_scheduler.CosineAnnealingWarmRestarts:
        optimizer = th.optim.SGD([th.nn.Parameter(th.zeros(1))], lr=self.initial)
        t0 = max(1, round(self.t0_fraction * self._TICKS))
        return th.optim.lr_scheduler.CosineAnnealingWarmRestarts(optimizer, T_0=t0, T_mult=self.t_mult, eta_min=self.eta_min)

    def __call__(self, progress_remaining: float) -> float:
        if self._scheduler is None:
            self._scheduler = self._build()
        # at progress 0 the last cycle ends, not restarts
        ticks = min((1.0 - progress_remaining) * self._TICKS, self._TICKS - 1e-6)
        self._scheduler.step(ticks)
        return float(self._scheduler.optimizer.param_groups[0]["lr"])

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_scheduler"} | {"_scheduler": None}

    def __repr__(self) -> str:
        return f"SGDRSchedule(initial={self.initial}, eta_min={self.eta_min}, t0_fraction={self.t0_fraction}, t_mult={self.t_mult})"


def linear_decay(start: float, end: float, progress_remaining: float) -> float:
    """Linear interpolation from ``start`` (progress 1) to ``end`` (progress 0)."""
    return end + (start - end) * progress_remaining
