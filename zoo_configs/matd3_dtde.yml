# DTDE of Yu & Lee: the same two agents, each critic sees only its own agent: Q_i(o_i, a_i).
# Agent 1 (translation): o1 in R^15 -> (f, tau), actor [16, 16]; agent 2 (yaw): o2 -> M3, actor [8, 8].
QuadrotorMARL-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  mode: dtde
  learning_rate: 1.0e-4
  sgdr_kwargs: {eta_min: 1.0e-6, t0_fraction: 1.0, t_mult: 1}
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  policy_delay: 3
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  learning_starts: 10000
  noise_type: normal
  noise_std: 0.3
  final_action_noise: 0.05
  max_grad_norm: 100.0
  lambda_t: 0.6
  lambda_s: 0.3
  lambda_m: 0.4                  # toward (f, tau) = (mg, 0) and M3 = 0
  caps_sigma: 0.05
  policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[512, 512], optimizer_class=AdamW)"
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 50000, n_starts: 10}
  env_kwargs: {domain_randomization: true}
