# The reproduction of Yu & Lee (benchmarks/reproduce.py): which runs, how long, how evaluated.
# Each method trains from its own zoo config (the paper's recipe); a budget may override
# hyperparameters for every method. Unknown keys are refused.
methods:                           # hyperparams: the method's overrides under every recipe (before the budget's)
  ctde: {algo: matd3, env: QuadrotorMARL-v0, conf: matd3.yml}
  dtde: {algo: matd3, env: QuadrotorMARL-v0, conf: matd3_dtde.yml, hyperparams: {mode: dtde}}
  sarl: {algo: caps_td3, env: QuadrotorSARL-v0, conf: caps_td3.yml}
recipes:                           # beyond the paper: a zoo config per method; `paper` is the methods' own
  recommended: {ctde: matd3_recommended.yml, dtde: matd3_recommended.yml, sarl: caps_td3_recommended.yml}
budgets:
  paper:                           # the paper: 1.5M steps, 5 seeds (a bigger machine or a GPU)
    n_timesteps: 1500000
    seeds: [0, 1, 2, 3, 4]
    hyperparams: {}
  quick:                           # a fifth of the paper's steps, 3 seeds: hours on 2 CPU cores
    n_timesteps: 300000
    seeds: [0, 1, 2]
    hyperparams:
      learning_rate: 3.0e-4        # a fifth of the steps: 3x the paper's first step size, still -> 1e-6 by SGDR
      mixed_precision: true        # bf16 autocast; the published quick runs predate the fp32 critic output layer (docs/results.md)
      buffer_size: 300000          # never wraps in 300k steps: the same algorithm, a smaller file to checkpoint
  acc24:                           # the released ACC24 code's schedule step for step, to its checkpoints' 1.44-2.18M steps
    n_timesteps: 1600000           # docs/reproduction.md lists where it still differs from the released code
    seeds: [0, 1]                  # published: --methods ctde dtde, and --methods sarl --seeds 0
    hyperparams:
      learning_starts: 500000      # 500k steps of uniform random actions before the first update
      learning_rate: 1.0e-4
      sgdr_kwargs: {eta_min: 1.0e-6, t0_updates: 3500000}   # one cosine per optimizer, stepped per update
      final_action_noise: 0.05     # sigma = 0.3 - 5e-8 t from step 0: 0.3 -> 0.05 over 5M steps
      noise_decay_steps: 5000000
      buffer_size: 1000000
      mixed_precision: false
  recommended:                     # the recommended recipe in its own 150k steps (docs/results.md)
    n_timesteps: 150000
    seeds: [0, 1, 2]
    recipe: recommended
evaluation:
  eval_freq: 10000                 # eval return without noise, as the paper's learning curves
  n_eval_episodes: 5
  checkpoint_freq: 20000           # model + replay buffer, for resuming
  protocol_starts: 100
  yaw0_deg: [30, 150]
  physics: [ode, pybullet]         # pybullet: the `realistic` preset
  trajectory_start: 0              # the start of the trajectory figure (psi0 = 150 deg)
