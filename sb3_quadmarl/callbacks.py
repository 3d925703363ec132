"""Callbacks: the evaluation protocol during training, logged to TensorBoard."""

from __future__ import annotations

from dataclasses import fields

from stable_baselines3.common.callbacks import BaseCallback

from sb3_quadmarl.evaluation.protocol import ProtocolConfig, run_protocol


class ProtocolEvalCallback(BaseCallback):
    """Every ``eval_freq`` steps, fly the model through a short evaluation protocol and log
    ``eval/ex_cm``, ``eval/eb1_deg`` and ``eval/crashes`` (per initial heading error).

    :param eval_freq: env steps between evaluations (per training env).
    :param n_starts: starts per heading error. :param yaw0_deg: initial heading errors [deg].
    :param duration_s: episode length [s]. :param env_kwargs: options of the evaluation env on
        top of the training env's own configuration (domain randomization is always off).
    """

    def __init__(self, eval_freq: int = 10_000, n_starts: int = 10, yaw0_deg: tuple[float, ...] = (30.0, 150.0), duration_s: float = 7.0, env_kwargs: dict | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.eval_freq, self.env_kwargs = eval_freq, env_kwargs
        self.config = ProtocolConfig(n_starts=n_starts, yaw0_deg=tuple(yaw0_deg), duration_s=duration_s)
        self._task: str | None = None
        self._env_kwargs: dict = {}

    def _on_training_start(self) -> None:
        core = self.training_env.get_attr("_core")[0]
        self._task = core.task.name
        self._env_kwargs = {f.name: getattr(core.cfg, f.name) for f in fields(core.cfg)} | (self.env_kwargs or {})

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            for row in run_protocol(self.model, self._task, self.config, env_kwargs=self._env_kwargs):
                tag = f"{row.yaw0_deg:.0f}deg"
                self.logger.record(f"eval/ex_cm_{tag}", row.ex_cm)
                self.logger.record(f"eval/eb1_deg_{tag}", row.eb1_deg)
                self.logger.record(f"eval/crashes_{tag}", row.crashes)
            self.logger.dump(self.num_timesteps)
        return True
