"""Callbacks: the evaluation protocol during training, logged, and the model it selects."""

from __future__ import annotations

import json
import os
from dataclasses import fields
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

from sb3_quadmarl.evaluation.protocol import ProtocolConfig, ProtocolRow, run_protocol

BEST_PROTOCOL_MODEL = "best_protocol_model.zip"
BEST_PROTOCOL_INFO = "best_protocol.json"


class ProtocolEvalCallback(BaseCallback):
    """Every ``eval_freq`` steps, fly the model through a short protocol and log ``eval/*`` per initial heading
    error; the crash-free model of lowest mean final ||e_x|| goes to ``best_model_save_path`` as
    ``best_protocol_model.zip`` with ``best_protocol.json`` (step, score, rows), which a resumed run reads back.

    :param eval_freq: env steps between evaluations (per training env).
    :param n_starts: starts per heading error.
    :param yaw0_deg: initial heading errors [deg].
    :param duration_s: episode length [s].
    :param env_kwargs: options of the evaluation env on top of the training env's own
        configuration (domain randomization is always off).
    :param best_model_save_path: folder for the protocol-selected model; None keeps none.
    :param verbose: SB3's verbosity level.
    """

    def __init__(self, eval_freq: int = 10_000, n_starts: int = 10, yaw0_deg: tuple[float, ...] = (30.0, 150.0), duration_s: float = 7.0,
                 env_kwargs: dict | None = None, best_model_save_path: str | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.eval_freq, self.env_kwargs = eval_freq, env_kwargs
        self.config = ProtocolConfig(n_starts=n_starts, yaw0_deg=tuple(yaw0_deg), duration_s=duration_s)
        self.best_model_save_path = best_model_save_path
        self.best_score: float | None = None
        self._task: str | None = None
        self._env_kwargs: dict = {}

    def _on_training_start(self) -> None:
        core = self.training_env.get_attr("_core")[0]
        self._task = core.task.name
        self._env_kwargs = {f.name: getattr(core.cfg, f.name) for f in fields(core.cfg)} | (self.env_kwargs or {})
        info = self._info_path()
        if info is not None and info.exists():  # a resumed run: beat the model kept so far
            self.best_score = json.loads(info.read_text())["score"]

    def _info_path(self) -> Path | None:
        return None if self.best_model_save_path is None else Path(self.best_model_save_path) / BEST_PROTOCOL_INFO

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            rows = run_protocol(self.model, self._task, self.config, env_kwargs=self._env_kwargs)
            for row in rows:
                tag = f"{row.yaw0_deg:.0f}deg"
                self.logger.record(f"eval/ex_cm_{tag}", row.ex_cm)
                self.logger.record(f"eval/eb1_deg_{tag}", row.eb1_deg)
                self.logger.record(f"eval/crashes_{tag}", row.crashes)
                if row.ex_final_cm is not None:
                    self.logger.record(f"eval/ex_final_cm_{tag}", row.ex_final_cm)
                    self.logger.record(f"eval/eb1_final_deg_{tag}", row.eb1_final_deg)
            self._keep_if_best(rows)
            self.logger.dump(self.num_timesteps)
        return True

    def _keep_if_best(self, rows: list[ProtocolRow]) -> None:
        if any(r.crashes or r.ex_final_cm is None for r in rows):  # not eligible
            return
        score = sum(r.ex_final_cm for r in rows) / len(rows)
        if self.best_score is not None and score >= self.best_score:
            return
        self.best_score = score
        self.logger.record("eval/best_protocol_ex_final_cm", score)
        if self.best_model_save_path is None:
            return
        folder = Path(self.best_model_save_path)
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f"tmp_{BEST_PROTOCOL_MODEL}"
        self.model.save(tmp)
        os.replace(tmp, folder / BEST_PROTOCOL_MODEL)
        info = {"num_timesteps": self.model.num_timesteps, "score": score, "rows": [r.to_dict() for r in rows]}
        self._info_path().write_text(json.dumps(info, indent=1))
