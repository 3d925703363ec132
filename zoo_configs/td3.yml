# Stock SB3 TD3 on the SARL env with the paper's networks and recipe minus the CAPS terms,
# the reference for what the regularizers and the MARL split buy.
QuadrotorSARL-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  learning_rate: 1.0e-4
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
  policy_kwargs: "dict(net_arch=dict(pi=[16, 16], qf=[512, 512]), optimizer_class=AdamW)"
  env_kwargs: {domain_randomization: true}
