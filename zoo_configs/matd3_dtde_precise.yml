# DTDE with the precise recipe: beyond the paper, measured in docs/results.md ("Toward precise flight").
# The paper's recipe (matd3_dtde.yml) with: fp32 critics 256 wide (3x the speed of 512 here), the released
# code's schedules in steps (lr 3e-4 with an SGDR period of 3.5M updates, noise 0.3 - 5e-8 t), a linear
# position term k_x_abs 3, and the short protocol every 10k steps (it keeps best_protocol_model.zip).
QuadrotorMARL-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  mode: dtde
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-6, t0_updates: 3500000}
  buffer_size: 300000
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
  noise_decay_steps: 5000000      # sigma = 0.3 - 5e-8 t, as the released code
  max_grad_norm: 100.0
  lambda_t: 0.6
  lambda_s: 0.3
  lambda_m: 0.4                  # toward (f, tau) = (mg, 0) and M3 = 0
  caps_sigma: 0.05
  policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[256, 256], optimizer_class=AdamW)"
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
  env_kwargs: {domain_randomization: true, k_x_abs: 3.0}
