# CTDE with the precise recipe: beyond the paper, measured in docs/results.md ("Toward precise flight"),
# arm w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_kxabs3 of ablation.yml: final models of 3 seeds at 4.97 +- 1.80 cm /
# 1.96 +- 0.29 deg (30 deg, training env) and 8.96 cm in PyBullet at 150 deg, 0 crashes in 3600 starts.
# The paper's recipe (matd3.yml) with: fp32 critics 128 wide (1.9x the speed of 256 here), noise
# 0.3 - 5e-8 t as the released code, the learning rate annealed 3e-4 -> 1e-4 by a cosine over the run,
# the yaw agent's CAPS weights scaled to its 0.258 N m action (x 0.258^2), the mirror-symmetry term
# (lambda_sym) with half of every batch mirrored for the critics (mirror_batch), the critics reading
# e_x and e_b1 at 10x and 18x as well (critic_zoom), a linear position term k_x_abs 3, the actor
# averaged over the second half (ActorAveragingCallback) and the short protocol every 10k steps (it
# keeps best_protocol_model.zip).
QuadrotorMARL-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  mode: ctde
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-4, t0_fraction: 1.0}   # one cosine over the run, no restart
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
  lambda_t: [0.6, 0.04]          # translation, yaw (0.6 x 0.258^2)
  lambda_s: [0.3, 0.02]
  lambda_m: [0.4, 0.027]         # toward (f, tau) = (mg, 0) and M3 = 0
  lambda_sym: [1.0, 0.067]       # beyond the paper: the goal frame's vertical mirrors
  mirror_batch: 0.5              # beyond the paper: half of every batch mirrored through the heading
  critic_zoom: {e_x: 10, e_b1: 18}   # beyond the paper: the critics read e_x, e_b1 at 10x, 18x as well
  caps_sigma: 0.05
  policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW)"
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
    - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 25000, start_fraction: 0.5}
  env_kwargs: {domain_randomization: true, k_x_abs: 3.0}
