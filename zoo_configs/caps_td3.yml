# SARL of Yu & Lee: one CAPS-TD3 agent, four motor thrusts. The paper's Table I recipe.
# CAPSTD3Policy defaults = the paper's networks: actor [16, 16] tanh, twin critics [512, 512], AdamW.
QuadrotorSARL-v0: &sarl
  n_timesteps: 1500000
  policy: MlpPolicy
  learning_rate: 1.0e-4          # -> 1e-6 by SGDR (torch's CosineAnnealingWarmRestarts)
  sgdr_kwargs: {eta_min: 1.0e-6, t0_fraction: 1.0, t_mult: 1}
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  policy_delay: 3                # target update interval
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  learning_starts: 10000
  noise_type: normal
  noise_std: 0.3                 # exploration noise 0.3 -> 0.05, linear over training
  final_action_noise: 0.05
  max_grad_norm: 100.0           # maximum global norm
  lambda_t: 0.6                  # CAPS temporal smoothness L_T
  lambda_s: 0.3                  # CAPS spatial smoothness L_S (observation perturbation)
  lambda_m: 0.4                  # magnitude term L_M toward hover thrust
  caps_sigma: 0.05
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 50000, n_starts: 10}
  env_kwargs: {domain_randomization: true}

