"""Callbacks: the evaluation protocol during training, logged to TensorBoard, and the model it
selects; an average of the actor's recent weights for the final model."""

from __future__ import annotations

import json
import os
from dataclasses import fields
from pathlib import Path

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import polyak_update

from sb3_quadmarl.evaluation.protocol import ProtocolConfig, ProtocolRow, run_protocol

BEST_PROTOCOL_MODEL = "best_protocol_model.zip"
BEST_PROTOCOL_INFO = "best_protocol.json"
RAW_FINAL_MODEL = "final_raw_model.zip"


def protocol_score(rows: list[ProtocolRow]) -> float | None:
    """The selection score of a protocol run: the final ||e_x|| [cm] averaged over the initial
    heading errors, or None (not eligible) when any start crashed."""
    if any(r.crashes or r.ex_final_cm is None for r in rows):
        return None
    return sum(r.ex_final_cm for r in rows) / len(rows)


class ProtocolEvalCallback(BaseCallback):
    """Every ``eval_freq`` steps, fly the model through a short evaluation protocol and log
    ``eval/ex_cm``, ``eval/ex_final_cm``, ``eval/eb1_deg`` and ``eval/crashes`` (per initial
    heading error); keep the best model by it.

    The released code kept its checkpoints by a precision test (every eval episode ending within
    5 cm), not by return, which barely changes over the last 20 cm. Likewise, with
    ``best_model_save_path`` set, the model with the lowest :func:`protocol_score` (final ||e_x||,
    no crash) is saved there as ``best_protocol_model.zip``, with ``best_protocol.json`` (step,
    score, rows) beside it; a resumed run reads that file back, so the selection continues.
    rl_zoo3 runs get the run folder as the path (``sb3_quadmarl.zoo``).

    :param eval_freq: env steps between evaluations (per training env).
    :param n_starts: starts per heading error. :param yaw0_deg: initial heading errors [deg].
    :param duration_s: episode length [s]. :param env_kwargs: options of the evaluation env on
        top of the training env's own configuration (domain randomization is always off).
    :param best_model_save_path: folder for the protocol-selected model; None keeps none.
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
        score = protocol_score(rows)
        if score is None or (self.best_score is not None and score >= self.best_score):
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


class ActorAveragingCallback(BaseCallback):
    """An exponential moving average of the actor's weights over the late part of training; at the
    end of ``learn`` the actor takes the average, so the final model (and its saved zip) flies it.

    With a fixed or slowly falling learning rate, the short protocol's final error swings by a
    factor of 2-3 from one evaluation to the next (docs/results.md, "Toward precise flight"): the
    last update picks one point of an oscillation. Averaging the weights of one run's recent
    actors (Polyak & Juditsky 1992; Nikishin et al. 2018) flies its centre. Training itself uses
    the raw actor throughout (the callback only reads it), so a run with it trains exactly as one
    without; ``best_model.zip`` and ``best_protocol_model.zip`` stay raw snapshots, and with
    ``raw_model_save_path`` the raw final model is saved there as ``final_raw_model.zip`` before
    the swap (rl_zoo3 runs get the run folder, as for :class:`ProtocolEvalCallback`). An
    interrupted run (``TrainingInterrupted``) never reaches the end of ``learn``, so its
    checkpoint keeps the raw actor and the average (this callback's state) apart.

    :param halflife_steps: env steps over which an actor's weight in the average halves.
    :param start_fraction: the average starts from the actor at this fraction of the run's total
        env steps (fixed at the first ``learn``, so a resumed run keeps it).
    :param raw_model_save_path: folder for the raw final model; None keeps none.
    :param agents: MATD3 only: the agents whose actors are averaged (indices in the env's agent
        order, e.g. ``[0]`` for the translation agent); the others fly their last actor. None
        averages the whole actor. Over 300k steps the average flew closer to the goal than the
        last translation actor on 3 of 3 seeds and turned slower than the last yaw actor on 3 of 3
        (docs/results.md, twenty-first sitting): an average blurs the yaw actor's sharp switch.
    """

    def __init__(self, halflife_steps: int = 15_000, start_fraction: float = 0.5, raw_model_save_path: str | None = None,
                 agents: list[int] | None = None, verbose: int = 0) -> None:
        super().__init__(verbose)
        if not halflife_steps > 0:
            raise ValueError(f"halflife_steps must be > 0, got {halflife_steps}")
        if not 0.0 <= start_fraction < 1.0:
            raise ValueError(f"start_fraction must lie in [0, 1), got {start_fraction}")
        if agents is not None and (not agents or len(set(agents)) != len(agents)
                                   or not all(isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in agents)):
            raise ValueError(f"agents must be None or a non-empty list of distinct agent indices, got {agents!r}")
        self.halflife_steps, self.start_fraction = halflife_steps, start_fraction
        self.agents = None if agents is None else list(agents)
        self.raw_model_save_path = raw_model_save_path
        self.start_step: int | None = None
        self.average: list[th.Tensor] | None = None

    def _on_training_start(self) -> None:
        if self.start_step is None:
            self.start_step = int(self.start_fraction * self.model._total_timesteps)
        self._averaged_parameters()  # a bad agent index fails here, not at the end of the run

    def _averaged_parameters(self) -> list[th.Tensor]:
        actor = self.model.actor
        if self.agents is None:
            return list(actor.parameters())
        n_agents = len(getattr(actor, "agents", ()))
        if not n_agents:
            raise ValueError(f"ActorAveragingCallback(agents={self.agents}) needs a multi-agent actor (MATD3), got {type(actor).__name__}")
        if max(self.agents) >= n_agents:
            raise ValueError(f"ActorAveragingCallback(agents={self.agents}): the actor has {n_agents} agents (indices 0-{n_agents - 1})")
        return [p for i in self.agents for p in actor.agent_network(i).parameters()]

    def _on_step(self) -> bool:
        if self.model.num_timesteps < self.start_step:
            return True
        params = self._averaged_parameters()
        if self.average is None:
            self.average = [p.detach().clone() for p in params]
        else:
            polyak_update(params, self.average, 1.0 - 0.5 ** (self.training_env.num_envs / self.halflife_steps))
        return True

    def _on_training_end(self) -> None:
        if self.average is None:
            return
        if self.raw_model_save_path is not None:
            Path(self.raw_model_save_path).mkdir(parents=True, exist_ok=True)
            self.model.save(Path(self.raw_model_save_path) / RAW_FINAL_MODEL)
        with th.no_grad():
            for p, a in zip(self._averaged_parameters(), self.average, strict=True):
                p.copy_(a)
        if self.verbose:
            print(f"ActorAveragingCallback: the actor is the average since step {self.start_step}")
