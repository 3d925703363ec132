# SARL with the precise recipe: beyond the paper, measured in docs/results.md ("Toward precise flight").
# CTDE's precise recipe (matd3_precise.yml) where it applies to one agent with four motor thrusts: fp32
# critics 128 wide, noise 0.3 - 5e-8 t, the learning rate annealed 3e-4 -> 1e-4 by a cosine over the
# run, the critics reading e_x and e_b1 at 10x and 18x as well (critic_zoom), a linear position term
# k_x_abs 3, the actor averaged over the second half and the short protocol every 10k steps. Left out
# because they have no single-agent form here: the per-agent CAPS weights (one action, the paper's
# weights) and the mirror terms (lambda_sym, mirror_batch: no mirror of the motor-thrust action is
# implemented). tests/test_ablation.py checks the shared lines against matd3_precise.yml.
QuadrotorSARL-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[16, 16], qf=[128, 128]), optimizer_class=AdamW)"
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-4, t0_fraction: 1.0}   # one cosine over the run, no restart
  buffer_size: 300000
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
  lambda_t: 0.6
  lambda_s: 0.3
  lambda_m: 0.4                   # toward the hover thrusts
  critic_zoom: {e_x: 10, e_b1: 18}   # beyond the paper: the critics read e_x, e_b1 at 10x, 18x as well
  caps_sigma: 0.05
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
    - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 25000, start_fraction: 0.5}
  env_kwargs: {domain_randomization: true, k_x_abs: 3.0}
