# The reproduction of Yu & Lee (benchmarks/reproduce.py): which runs, how long, how evaluated.
# Each method trains from its own zoo config (the paper's recipe); a budget may override
# hyperparameters for every method. Unknown keys are refused.
methods:
  ctde: {algo: matd3, env: QuadrotorMARL-v0, conf: matd3.yml}
  dtde: {algo: matd3, env: QuadrotorMARL-v0, conf: matd3_dtde.yml}
  sarl: {algo: caps_td3, env: QuadrotorSARL-v0, conf: caps_td3.yml}
recipes:                           # beyond the paper: a zoo config per method; `paper` is the methods' own
  precise: {ctde: matd3_precise.yml, dtde: matd3_dtde_precise.yml, sarl: caps_td3_precise.yml}
  precise_150k: {ctde: matd3_precise_150k.yml, dtde: matd3_dtde_precise_150k.yml, sarl: caps_td3_precise_150k.yml}
  precise_150k_raw: {ctde: matd3_precise_150k_raw.yml, dtde: matd3_dtde_precise_150k_raw.yml, sarl: caps_td3_precise_150k_raw.yml}
  precise_300k: {ctde: matd3_precise_300k.yml, dtde: matd3_dtde_precise_300k.yml, sarl: caps_td3_precise_300k.yml}
  precise_150k_pretanh: {ctde: matd3_precise_150k_pretanh.yml, dtde: matd3_dtde_precise_150k_pretanh.yml, sarl: caps_td3_precise_150k_raw.yml}   # SARL has no equivariant actor
  precise_150k_g97yaw: {ctde: matd3_precise_150k_g97yaw.yml, dtde: matd3_dtde_precise_150k_g97yaw.yml, sarl: caps_td3_precise_150k_raw.yml}   # SARL has no yaw agent to discount apart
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
    seeds: [0, 1]                  # the issue's runs: --methods ctde dtde, and --methods sarl --seeds 0
    hyperparams:
      learning_starts: 500000      # 500k steps of uniform random actions before the first update
      learning_rate: 1.0e-4
      sgdr_kwargs: {eta_min: 1.0e-6, t0_updates: 3500000}   # one cosine per optimizer, stepped per update
      final_action_noise: 0.05     # sigma = 0.3 - 5e-8 t from step 0: 0.3 -> 0.05 over 5M steps
      noise_decay_steps: 5000000
      buffer_size: 1000000
      mixed_precision: false
  precise:                         # the issue's budget with the precise recipe (docs/results.md, "Toward precise flight")
    n_timesteps: 300000
    seeds: [0, 1, 2]
    recipe: precise
  precise_150k:                    # the precise_150k recipe in its own 150k steps (docs/results.md, "twelfth sitting")
    n_timesteps: 150000
    seeds: [0, 1, 2]
    recipe: precise_150k
  precise_150k_raw:                # precise_150k whose final models are the runs' last actors (docs/results.md, "thirteenth sitting")
    n_timesteps: 150000
    seeds: [0, 1, 2]
    recipe: precise_150k_raw
  precise_150k_pretanh:            # precise_150k_raw with the yaw actor averaged before its tanh (docs/results.md, "fourteenth sitting")
    n_timesteps: 150000
    seeds: [0, 1, 2]
    recipe: precise_150k_pretanh
  precise_300k:                    # precise_150k_raw for the issue's 300k steps, the translation actor averaged (docs/results.md, "twenty-first sitting")
    n_timesteps: 300000
    seeds: [0, 1, 2]
    recipe: precise_300k
  precise_150k_g97yaw:             # precise_150k_raw with the yaw agent's critics at gamma 0.97 (docs/results.md, "thirtieth sitting")
    n_timesteps: 150000
    seeds: [0, 1, 2]
    recipe: precise_150k_g97yaw
evaluation:
  eval_freq: 10000                 # eval return without noise, as the paper's learning curves
  n_eval_episodes: 5
  checkpoint_freq: 20000           # model + replay buffer, for resuming
  protocol_starts: 100
  yaw0_deg: [30, 150]
  physics: [ode, pybullet]         # pybullet: the `realistic` preset
  trajectory_start: 0              # the start of the trajectory figure (psi0 = 150 deg)
