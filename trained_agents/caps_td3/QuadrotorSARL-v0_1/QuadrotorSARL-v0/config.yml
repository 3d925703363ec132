!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 256
  - - buffer_size
    - 150000
  - - callback
    - - sb3_quadmarl.callbacks.ProtocolEvalCallback:
          eval_freq: 10000
          n_starts: 10
  - - caps_sigma
    - 0.05
  - - critic_zoom
    - e_b1: 18
      e_x: 10
  - - env_kwargs
    - alpha: 1.0
      domain_randomization: true
      k_x_abs: 3.0
  - - final_action_noise
    - 0.05
  - - gamma
    - 0.99
  - - lambda_m
    - 0.4
  - - lambda_s
    - 0.3
  - - lambda_t
    - 0.6
  - - learning_rate
    - 0.0003
  - - learning_starts
    - 10000
  - - max_grad_norm
    - 100.0
  - - n_steps
    - 3
  - - n_timesteps
    - 150000
  - - noise_decay_steps
    - 5000000
  - - noise_std
    - 0.3
  - - noise_type
    - normal
  - - policy
    - MlpPolicy
  - - policy_delay
    - 3
  - - policy_kwargs
    - dict(net_arch=dict(pi=[16, 16], qf=[128, 128]), optimizer_class=AdamW, q_offset=90.0)
  - - sgdr_kwargs
    - eta_min: 0.0001
      t0_fraction: 1.0
  - - target_noise_clip
    - 0.5
  - - target_policy_noise
    - 0.2
  - - tau
    - 0.005
