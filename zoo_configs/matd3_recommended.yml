# The recommended recipe (docs/results.md): the paper's CTDE with the departures that reach its accuracy
# in 150k steps, each marked "beyond the paper" below and explained in docs/algorithms.md.
# DTDE: the same file with -params "mode:'dtde'" (benchmarks/reproduce.py's dtde method sets it).
QuadrotorMARL-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  mode: ctde
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-4, t0_fraction: 1.0}   # one cosine over the run, no restart
  buffer_size: 150000            # never wraps in 150k steps
  batch_size: 256
  gamma: 0.99                    # the translation agent's; agent_gamma sets each agent's
  agent_gamma: [0.99, 0.97]      # translation, yaw: beyond the paper, one discount per agent (docs/algorithms.md)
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
  n_steps: 3                     # beyond the paper: 3-step returns (sb3_quadmarl/common/buffers.py)
  lambda_t: [0.6, 0.04]          # translation, yaw (0.6 x 0.258^2)
  lambda_s: [0.3, 0.02]
  lambda_m: [0.4, 0.0]           # toward (f, tau) = (mg, 0); none on M3 (the equivariant yaw actor holds M3 = 0 on the goal)
  lambda_sym: [1.0, 0.067]       # beyond the paper: the goal frame's vertical mirrors
  mirror_batch: 0.5              # beyond the paper: half of every batch mirrored through the heading
  critic_zoom: {e_x: 10, e_b1: 18}   # beyond the paper: the critics read e_x, e_b1 at 10x, 18x as well
  caps_sigma: 0.05
  equivariant_actor: [false, true]   # beyond the paper: the yaw actor averaged over the mirror through the heading
  policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=[90.0, 30.0])"
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
  env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0}   # alpha: the integrals leak in 1 s
