"""TD3 with the paper's policy regularization per agent: the part CAPS-TD3 and MATD3 share."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer
from sb3_quadmarl.common.hooked_td3 import HookedTD3
from sb3_quadmarl.common.regularizers import CAPSGroup, MirrorMap, caps_penalty
from sb3_quadmarl.common.zoom import zoom_columns

PerAgent = float | list[float]
NO_MIRROR = ("QuadrotorMARL-v0 has them, unless frame stacking or observation normalization changes its observation; "
             "the SARL observation has none")


class RegularizedTD3(HookedTD3):
    """:class:`HookedTD3` plus the regularizer settings of every agent.

    :param lambda_t: weight of the temporal smoothness L_T = D(pi(s_t), pi(s_{t+1})), D the mean
        squared difference; one value for every agent or one per agent (0 disables it).
    :param lambda_s: weight of the spatial smoothness L_S = D(pi(s), pi(s + N(0, caps_sigma))).
    :param lambda_m: weight of the magnitude term L_M = D(pi(s), a_bar), a_bar the env's
        ``nominal_action`` (else the centre of the action space).
    :param lambda_sym: weight of the mirror-symmetry term L_sym = D(pi(g s), rho(g) pi(s)) over the
        env's mirrors g that hold for the agent (beyond the paper; needs an env with ``symmetries``).
    :param mirror_batch: fraction of every sampled batch replaced by its mirror image
        (g s, rho(g) a, r, g s') under a mirror that holds for every agent; 0 samples as SB3 does.
    :param critic_zoom: observation fields the critics also read as clip(factor o_c, -1, 1), as
        ``{field: factor}`` (:mod:`sb3_quadmarl.common.zoom`; beyond the paper); ``None``: none.
    :param caps_sigma: standard deviation of the observation perturbation of L_S.

    ``n_steps`` > 1 samples n-step returns from a
    :class:`~sb3_quadmarl.common.buffers.MultiAgentReplayBuffer`, which keeps s_{t+1} for L_T.
    """

    def __init__(self, policy: Any, env: Any, *args: Any, lambda_t: PerAgent = 0.6, lambda_s: PerAgent = 0.3, lambda_m: PerAgent = 0.4,
                 lambda_sym: PerAgent = 0.0, mirror_batch: float = 0.0, critic_zoom: dict[str, float] | None = None,
                 caps_sigma: float = 0.05, _init_setup_model: bool = True, **kwargs: Any) -> None:
        self.lambda_t, self.lambda_s, self.lambda_m, self.lambda_sym = lambda_t, lambda_s, lambda_m, lambda_sym
        self.caps_sigma, self.mirror_batch, self.critic_zoom = caps_sigma, mirror_batch, dict(critic_zoom) if critic_zoom else None
        self.symmetries: tuple | None = None  # the env's, read at set-up and saved with the model
        self.symmetry_agents: tuple[str, ...] = ()  # the env's agents the mirrors refer to
        self.nominal_action_scaled: np.ndarray | None = None
        super().__init__(policy, env, *args, _init_setup_model=False, **kwargs)
        if _init_setup_model:
            self._setup_model()

    def _agent_slices(self) -> list[tuple[str, slice]]:
        """(log prefix, joint-action slice) of each agent: one agent owning everything here."""
        return [("", slice(None))]

    def _agent_mirrors(self) -> list[tuple[int, ...]]:
        """Per agent of :meth:`_agent_slices`, the indices of the mirrors that hold for it."""
        return [self._mirrors_for_every_agent()]

    def _caps_groups(self) -> list[CAPSGroup]:
        """Each agent's regularizer weights, from the current ``lambda_*``; raises on a bad value."""
        agents = self._agent_slices()
        weights = {}
        for name in ("lambda_t", "lambda_s", "lambda_m", "lambda_sym"):
            value = np.asarray(getattr(self, name), dtype=float)
            values = np.broadcast_to(value, (len(agents),)) if value.ndim == 0 else value
            if values.shape != (len(agents),) or not np.all(np.isfinite(values) & (values >= 0)):
                raise ValueError(f"{name} must be a number >= 0 or one per agent ({len(agents)}), got {getattr(self, name)!r}")
            weights[name] = values
        mirrors = self._agent_mirrors()
        for i, (prefix, _) in enumerate(agents):
            if weights["lambda_sym"][i] > 0 and not mirrors[i]:
                raise ValueError(f"lambda_sym > 0 for {'agent ' + prefix.rstrip('/') if prefix else 'the single agent'}, but the env declares "
                                 f"no mirror symmetry that holds for it ({NO_MIRROR}): set lambda_sym=0")
        return [CAPSGroup(prefix, sl, *(float(weights[k][i]) for k in ("lambda_t", "lambda_s", "lambda_m", "lambda_sym")), mirrors[i])
                for i, (prefix, sl) in enumerate(agents)]

    def _read_symmetries(self) -> None:
        """The env's mirrors; none where the model's observations are not the env's own."""
        env = self.env
        symmetries = tuple(env.get_attr("symmetries")[0]) if env is not None and env.has_attr("symmetries") else ()
        normalized = self._vec_normalize_env is not None and getattr(self._vec_normalize_env, "norm_obs", False)
        if normalized or any(len(s.obs_index) != self.observation_space.shape[0] or len(s.action_index) != self.action_space.shape[0]
                             for s in symmetries):
            symmetries = ()
        self.symmetries = symmetries
        self.symmetry_agents = tuple(a.name for a in env.get_attr("agents")[0]) if env is not None and env.has_attr("agents") else ()

    def _symmetry_policy_kwargs(self) -> dict[str, Any]:
        """Policy keywords built from the env's mirrors before the policy is (none here)."""
        return {}

    def _mirrors_for_every_agent(self) -> tuple[int, ...]:
        """Indices of the mirrors that hold for every agent of the env."""
        return tuple(k for k, s in enumerate(self.symmetries) if set(self.symmetry_agents) <= set(s.agents))

    def _prepare_batch(self, replay_data: ReplayBufferSamples) -> ReplayBufferSamples:
        """With ``mirror_batch``, each sample is replaced by its mirror image with that probability."""
        if self.mirror_batch <= 0:
            return replay_data
        obs = replay_data.observations
        flip = th.rand(obs.shape[0], 1, device=obs.device) < self.mirror_batch
        pick = th.randint(len(self._joint_mirrors), (obs.shape[0], 1), device=obs.device)
        masks = [flip & (pick == k) for k in range(len(self._joint_mirrors))]  # the samples each mirror maps
        fields = {"observations": "obs", "next_observations": "obs", "step_next_observations": "obs", "actions": "action"}
        out = {}
        for name, kind in fields.items():
            value = getattr(replay_data, name, None)
            if value is None:  # no s_{t+1} of its own: a one-step batch
                continue
            for mask, m in zip(masks, self._joint_mirrors):
                value = th.where(mask, getattr(m, kind)(value), value)
            out[name] = value
        return replay_data._replace(**out)

    def _own_buffer(self) -> bool:
        """With ``n_steps`` > 1, make the replay buffer a ``MultiAgentReplayBuffer``; True when it is."""
        if self.n_steps <= 1:
            return False
        if self.replay_buffer_class is None:
            self.replay_buffer_class = MultiAgentReplayBuffer
        if not issubclass(self.replay_buffer_class, MultiAgentReplayBuffer):
            return False
        self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "n_steps": self.n_steps, "gamma": self.gamma}
        return True

    @staticmethod
    def _temporal_next(replay_data: ReplayBufferSamples) -> th.Tensor:
        """s_{t+1} for L_T (with n-step returns ``next_observations`` is s_{t+n})."""
        step_next = getattr(replay_data, "step_next_observations", None)
        return replay_data.next_observations if step_next is None else step_next

    def _caps_penalty(self, observations: th.Tensor, next_observations: th.Tensor, groups: list[CAPSGroup]):
        """pi(s) and each agent's regularizers (:func:`~sb3_quadmarl.common.regularizers.caps_penalty`)."""
        return caps_penalty(self.actor, observations, next_observations, self._nominal_tensor, self.caps_sigma, groups, self._mirror_maps)

    def _setup_model(self) -> None:
        if self.critic_zoom and self.env is not None:  # load() without an env keeps the saved columns
            columns = self.env.get_attr("observation_columns")[0] if self.env.has_attr("observation_columns") else None
            self.policy_kwargs = {**self.policy_kwargs, "critic_zoom": zoom_columns(self.critic_zoom, columns, self.observation_space.shape[0])}
        if self.symmetries is None:  # load() restores them without an env
            self._read_symmetries()
        self.policy_kwargs = {**self.policy_kwargs, **self._symmetry_policy_kwargs()}
        ours = self._own_buffer()
        with warnings.catch_warnings():
            if ours:  # SB3 warns that n_steps is ignored by a custom buffer class; ours takes it
                warnings.filterwarnings("ignore", message=r"`n_steps=\d+` is ignored because a custom `replay_buffer_class`")
            super()._setup_model()
        self._mirror_maps = [MirrorMap(s, self.device) for s in self.symmetries]
        self._joint_mirrors = [self._mirror_maps[k] for k in self._mirrors_for_every_agent()]
        if not (np.isfinite(self.mirror_batch) and 0.0 <= self.mirror_batch <= 1.0):
            raise ValueError(f"mirror_batch must be a fraction in [0, 1], got {self.mirror_batch!r}")
        if self.mirror_batch > 0 and not self._joint_mirrors:
            raise ValueError(f"mirror_batch > 0, but the env declares no mirror symmetry that holds for every agent ({NO_MIRROR}): set mirror_batch=0")
        groups = self._caps_groups()  # a bad weight is refused here, not at the first update
        if not (np.isfinite(self.caps_sigma) and self.caps_sigma >= 0):
            raise ValueError(f"caps_sigma must be a finite number >= 0, got {self.caps_sigma!r}")
        if any(g.lambda_t > 0 for g in groups) and (isinstance(self.replay_buffer, NStepReplayBuffer) or self.optimize_memory_usage):
            raise ValueError("lambda_t > 0 needs the true next observation s_{t+1}: SB3's NStepReplayBuffer and optimize_memory_usage=True "
                             "replace it; use the default buffer (n-step returns keep s_{t+1}) or set lambda_t=0")
        if self.nominal_action_scaled is None:  # a_bar on the actor's scale; load() restores it without an env
            has_nominal = self.env is not None and self.env.has_attr("nominal_action")
            self.nominal_action_scaled = (self.policy.scale_action(np.asarray(self.env.get_attr("nominal_action")[0], dtype=np.float32))
                                          .astype(np.float64) if has_nominal else np.zeros(self.action_space.shape))
        self._nominal_tensor = th.as_tensor(self.nominal_action_scaled, dtype=th.float32, device=self.device)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_nominal_tensor", "_mirror_maps", "_joint_mirrors"]
