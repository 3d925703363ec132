# A few minutes on 2 CPU cores: what `python train.py` runs with no flags (CTDE), to watch a
# learning curve appear in TensorBoard. Same recipe as matd3.yml / caps_td3.yml, tiny budget.
QuadrotorMARL-v0:
  n_timesteps: 8000
  policy: MlpPolicy
  mode: ctde
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-6}
  batch_size: 256
  policy_delay: 3
  learning_starts: 1000
  noise_type: normal
  noise_std: 0.3
  final_action_noise: 0.05
  max_grad_norm: 100.0
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 2000, n_starts: 10}
QuadrotorSARL-v0:
  n_timesteps: 8000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  sgdr_kwargs: {eta_min: 1.0e-6}
  batch_size: 256
  policy_delay: 3
  learning_starts: 1000
  noise_type: normal
  noise_std: 0.3
  final_action_noise: 0.05
  max_grad_norm: 100.0
  callback:
    - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 2000, n_starts: 10}
