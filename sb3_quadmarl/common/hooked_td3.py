"""SB3 2.9's TD3 with its losses moved into overridable hooks; the defaults train TD3's weights."""

from __future__ import annotations

import io
from contextlib import nullcontext
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, VectorizedActionNoise
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, ReplayBufferSamples
from stable_baselines3.common.utils import polyak_update, update_learning_rate
from torch.nn import functional as F

from sb3_quadmarl.common import actor_only as actor_only_saves
from sb3_quadmarl.common.denormals import flush_denormal_scope
from sb3_quadmarl.common.model_files import check_loads_as
from sb3_quadmarl.common.optim import clip_grad_norms, frozen
from sb3_quadmarl.common.schedules import SGDRSchedule, linear_decay, noise_progress_remaining

SelfHookedTD3 = TypeVar("SelfHookedTD3", bound="HookedTD3")
Logs = dict[str, float]


def base_noises(noise: ActionNoise | None) -> list[ActionNoise]:
    """The per-env noises of ``noise`` (itself where it is not vectorized; none for None)."""
    if noise is None:
        return []
    return list(noise.noises) if isinstance(noise, VectorizedActionNoise) else [noise]


class HookedTD3(TD3):
    """TD3 (Fujimoto et al. 2018) with loss hooks and the paper's training-recipe options.

    :param policy: as ``TD3``. :param env: as ``TD3``. Every other ``TD3`` argument is accepted.
    :param max_grad_norm: clip the critic's and the actor's gradients to this global norm
        (paper: 100); ``None`` leaves them alone, as TD3 does.
    :param final_action_noise: decay the ``NormalActionNoise``'s standard deviation linearly to
        this value over the training progress (paper: 0.3 -> 0.05); ``None`` keeps it constant.
    :param noise_decay_steps: decay it over this many env steps instead (from step 0, then held;
        released code: 5M steps).
    :param sgdr_kwargs: follow SGDR from the initial learning rate: keys of
        :class:`~sb3_quadmarl.common.schedules.SGDRSchedule` other than ``initial``. With
        ``t0_updates`` the critic and the actor each follow their own update count. A
        ``learning_rate`` of 0 (rl_zoo3's enjoy) stays 0.
    :param mixed_precision: run the networks' forward passes under bf16 autocast (weights,
        gradients, losses and the optimizer stay fp32).
    :param flush_denormal: flush denormals to zero on every torch thread while ``learn()`` runs,
        and put each thread's setting back after it.

    ``save(path, actor_only=True)`` writes the actor alone (:mod:`sb3_quadmarl.common.actor_only`);
    ``load`` reads it back into a model whose ``actor_only`` is True: it predicts, and refuses to train.
    """

    def __init__(self, policy: str | type, env: GymEnv | str, *args: Any, max_grad_norm: float | None = None,
                 final_action_noise: float | None = None, noise_decay_steps: int | None = None, sgdr_kwargs: dict[str, Any] | None = None,
                 mixed_precision: bool = False, flush_denormal: bool = True, _init_setup_model: bool = True, **kwargs: Any) -> None:
        self.mixed_precision, self.flush_denormal, self.max_grad_norm = mixed_precision, flush_denormal, max_grad_norm
        self.final_action_noise, self.noise_decay_steps, self.sgdr_kwargs = final_action_noise, noise_decay_steps, sgdr_kwargs
        self.initial_action_noise: np.ndarray | None = None
        self.actor_only = False  # True once loaded from an actor-only save (load() restores it)
        super().__init__(policy, env, *args, _init_setup_model=False, **kwargs)
        if _init_setup_model:
            self._setup_model()

    @classmethod
    def load(cls, path: str | Path | io.BufferedIOBase, *args: Any, **kwargs: Any):
        """SB3's ``load`` (same arguments), after checking that a ``path`` holds a model this class
        saved: a one-line ``ValueError`` otherwise (an open file is not checked)."""
        if isinstance(path, (str, Path)):
            check_loads_as(cls, path)
        return super().load(path, *args, **kwargs)

    def save(self, path: str | Path | io.BufferedIOBase, exclude: list[str] | None = None, include: list[str] | None = None,
             actor_only: bool | None = None) -> None:
        """SB3's ``save``; ``actor_only`` writes the actor's weights alone (what ``predict`` needs: no
        critics, target networks, optimizer moments).

        :param path: as SB3's. :param exclude: as SB3's. :param include: as SB3's.
        :param actor_only: True: an actor-only save; False: the full save (refused for a model loaded
            actor-only: it has no trained critics to write); None: as the model is.
        """
        if actor_only is False:
            actor_only_saves.check_trainable(self, "a full save")
        with actor_only_saves.saving_as(self, bool(actor_only) or self.actor_only):
            super().save(path, exclude, include)

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return actor_only_saves.torch_save_params(self, super()._get_torch_save_params())

    def _setup_model(self) -> None:
        # a rate of 0 (rl_zoo3's enjoy) has no cycle down to eta_min: it stays 0
        frozen_rate = isinstance(self.learning_rate, (int, float)) and self.learning_rate == 0
        if self.sgdr_kwargs and not isinstance(self.learning_rate, SGDRSchedule) and not frozen_rate:
            initial = self.learning_rate if isinstance(self.learning_rate, (int, float)) else self.learning_rate(1.0)
            unknown = sorted(set(self.sgdr_kwargs) - {"eta_min", "t0_fraction", "t_mult", "t0_updates"})
            if unknown:
                raise ValueError(f"unknown sgdr_kwargs key(s) {unknown}; valid: eta_min, t0_fraction, t_mult, t0_updates")
            self.learning_rate = SGDRSchedule(float(initial), **self.sgdr_kwargs)
        if self.max_grad_norm is not None and not self.max_grad_norm > 0:
            raise ValueError(f"max_grad_norm must be positive or None, got {self.max_grad_norm}")
        decay = self.noise_decay_steps
        if decay is not None and (isinstance(decay, bool) or int(decay) != decay or decay < 1):
            raise ValueError(f"noise_decay_steps must be an integer >= 1 or None, got {decay!r}")
        if decay is not None and self.final_action_noise is None:
            raise ValueError("noise_decay_steps needs final_action_noise: the value the noise decays to")
        super()._setup_model()
        noises = base_noises(self.action_noise)
        if self.final_action_noise is not None:
            if not noises or not all(isinstance(n, NormalActionNoise) for n in noises):
                raise ValueError("final_action_noise needs action_noise to be a NormalActionNoise")
            if self.initial_action_noise is None:  # not yet restored by load()
                self.initial_action_noise = np.array(noises[0]._sigma, dtype=np.float64)

    def _prepare_batch(self, replay_data: ReplayBufferSamples) -> ReplayBufferSamples:
        """The hook between sampling and both losses (none here: the batch as sampled)."""
        return replay_data

    def _critic_loss(self, replay_data: ReplayBufferSamples) -> tuple[th.Tensor, Logs]:
        """Clipped double-Q TD loss with target policy smoothing (TD3)."""
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        with th.no_grad():
            next_actions = self._smoothed_next_actions(replay_data)
            next_q_values = th.cat(self.critic_target(replay_data.next_observations, next_actions), dim=1)
            next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
            target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values
        current_q_values = self.critic(replay_data.observations, replay_data.actions)
        return sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values), {}

    def _smoothed_next_actions(self, replay_data: ReplayBufferSamples) -> th.Tensor:
        """Target policy smoothing: pi'(s') + clipped Gaussian noise, within [-1, 1]."""
        noise = replay_data.actions.clone().data.normal_(0, self.target_policy_noise)
        noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
        return (self.actor_target(replay_data.next_observations) + noise).clamp(-1, 1)

    def _actor_loss(self, replay_data: ReplayBufferSamples) -> tuple[th.Tensor, Logs]:
        """Deterministic policy gradient through the first critic: -Q1(s, pi(s))."""
        return -self._actor_q(replay_data.observations, self.actor(replay_data.observations)).mean(), {}

    def _actor_q(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Q1(s, a) for the actor loss, with the critic's own weight gradients skipped."""
        with frozen(self.critic):
            return self.critic.q1_forward(observations, actions)

    def _autocast(self) -> th.autocast:
        return th.autocast(device_type=self.device.type, dtype=th.bfloat16, enabled=self.mixed_precision)

    def _train_step(self, module: th.nn.Module, loss_fn, replay_data: ReplayBufferSamples, losses: list[float]) -> None:
        """One update of ``module`` on ``loss_fn``'s loss (computed under autocast), logged."""
        with self._autocast():
            loss, logs = loss_fn(replay_data)
        loss = loss.float()
        losses.append(loss.item())
        self._optimize(module, loss)
        for key, value in logs.items():
            self.logger.record_mean(key, value)

    def _optimize(self, module: th.nn.Module, loss: th.Tensor) -> None:
        module.optimizer.zero_grad()
        loss.backward()
        if self.max_grad_norm is not None:
            self._clip_gradients(module)
        module.optimizer.step()

    def _clip_gradients(self, module: th.nn.Module) -> None:
        clip_grad_norms([[p.grad for p in module.parameters() if p.grad is not None]], self.max_grad_norm)

    def _update_targets(self) -> None:
        """TD3's soft update theta' <- (1 - tau) theta' + tau theta of the critics and the actor, in two
        foreach ops over all their tensors; batch-norm statistics copied (SB3 GH issue #996)."""
        online, targets = zip(*[pair for net, target in ((self.critic, self.critic_target), (self.actor, self.actor_target))
                                for pair in zip(net.parameters(), target.parameters(), strict=True)])
        with th.no_grad():
            th._foreach_mul_(targets, 1 - self.tau)
            th._foreach_add_(targets, online, alpha=self.tau)
        polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
        polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        """SB3's progress schedule, or an SGDR in updates: each optimizer at its own count."""
        schedule = self.learning_rate
        if not (isinstance(schedule, SGDRSchedule) and schedule.t0_updates is not None):
            return super()._update_learning_rate(optimizers)
        critic_lr = schedule.at_update(self._n_updates)
        actor_lr = schedule.at_update(self._n_updates // self.policy_delay)
        update_learning_rate(self.critic.optimizer, critic_lr)
        update_learning_rate(self.actor.optimizer, actor_lr)
        self.logger.record("train/learning_rate", critic_lr)
        self.logger.record("train/actor_learning_rate", actor_lr)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        actor_only_saves.check_trainable(self, "train()")
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = self._prepare_batch(self.replay_buffer.sample(batch_size, env=self._vec_normalize_env))  # type: ignore[union-attr]
            self._train_step(self.critic, self._critic_loss, replay_data, critic_losses)
            if self._n_updates % self.policy_delay == 0:
                self._train_step(self.actor, self._actor_loss, replay_data, actor_losses)
                self._update_targets()
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if len(actor_losses) > 0:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))

    def _on_step(self) -> None:
        super()._on_step()
        noises = base_noises(self.action_noise)
        if self.final_action_noise is not None and noises:
            progress = noise_progress_remaining(self.num_timesteps, self._current_progress_remaining, self.noise_decay_steps)
            sigma = linear_decay(self.initial_action_noise, self.final_action_noise, progress)
            for noise in noises:
                noise._sigma = sigma.copy()
        if noises and isinstance(noises[0], NormalActionNoise):
            self.logger.record("train/noise_scale", float(np.mean(noises[0]._sigma)))

    def learn(self: SelfHookedTD3, total_timesteps: int, callback: MaybeCallback = None, log_interval: int = 4, tb_log_name: str = "",
              reset_num_timesteps: bool = True, progress_bar: bool = False) -> SelfHookedTD3:
        actor_only_saves.check_trainable(self, "learn()")  # before anything: no step is taken on random critics
        with flush_denormal_scope(True) if self.flush_denormal else nullcontext():
            return super().learn(total_timesteps, callback, log_interval, tb_log_name or type(self).__name__, reset_num_timesteps, progress_bar)
