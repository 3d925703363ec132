# The recommended recipe for SARL (docs/results.md): one CAPS-TD3 agent with the recommended recipe's
# departures that a single agent has (no agent_gamma, mirrors or equivariant actor: no yaw agent to apply them to).
QuadrotorSARL-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[16, 16], qf=[128, 128]), optimizer_class=AdamW, q_offset=90.0)"
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-4, t0_fraction: 1.0}   # one cosine over the run, no restart
  buffer_size: 150000            # never wraps in 150k steps
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  policy_delay: 3                 # the released code's actor_update_freq (SB3 TD3 default 2)
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  learning_starts: 10000
  noise_type: normal
  noise_std: 0.3
  final_action_noise: 0.05
  noise_decay_steps: 5000000      # sigma = 0.3 - 5e-8 t, as the released code
  max_grad_norm: 100.0
  n_steps: 3                     # beyond the paper: 3-step returns (sb3_quadmarl/common/buffers.py)
  lambda_t: 0.6
  lambda_s: 0.3
  lambda_m: 0.4                   # toward the hover thrusts
  critic_zoom: {e_x: 10, e_b1: 18}   # beyond the paper: the critics read e_x, e_b1 at 10x, 18x as well
  caps_sigma: 0.05
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
  env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0}   # alpha: the integrals leak in 1 s
