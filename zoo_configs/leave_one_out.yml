# Leave-one-out of the recommended recipe (benchmarks/reproduce.py --plan zoo_configs/leave_one_out.yml):
# each arm reverts one departure from the paper (or one tightly coupled pair) to the paper's value,
# everything else as zoo_configs/matd3_recommended.yml, CTDE, 150k steps, final models, the full protocol.
# Seeds from 100 up: no earlier choice used them. Screen on 100-102; an arm whose interval overlaps the
# recipe's gets 103-104, and so does the recipe (benchmarks/compare_arms.py: the rliable comparison, and
# the command for those seeds). The two 512-wide arms (critic_512, paper) cost 4x the others and come last.
methods:                           # CTDE only (the other methods and the evaluation as reproduce.yml's)
  ctde: {algo: matd3, env: QuadrotorMARL-v0, conf: matd3.yml}
budgets:
  screen:
    n_timesteps: 150000
    seeds: [100, 101, 102]
    recipe: recommended
arms:
  recipe:
    description: the recommended recipe itself
  lr_paper:
    description: "learning rate: the paper's 1e-4 with SGDR down to 1e-6, instead of 3e-4 down to 1e-4"
    hyperparams: {learning_rate: 1.0e-4, sgdr_kwargs: {eta_min: 1.0e-6, t0_fraction: 1.0}}
  noise_paper:
    description: "exploration noise: 0.3 -> 0.05 over the run (paper) instead of the released 0.3 - 5e-8 t"
    hyperparams: {noise_decay_steps: null}
  one_step:
    description: "returns: one-step TD targets (paper) instead of 3-step returns"
    hyperparams: {n_steps: 1}
  no_q_offset:
    description: "critic output: no constant offset (paper) instead of q_offset [90, 30]"
    hyperparams:
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW)"
  yaw_gamma_099:
    description: "discount: 0.99 for both agents (paper) instead of 0.97 for the yaw agent"
    hyperparams: {agent_gamma: null}
  yaw_caps_paper:
    description: "yaw regularizers: the translation agent's lambda_T, lambda_S, lambda_M (paper) instead of 0.04, 0.02, 0"
    hyperparams: {lambda_t: 0.6, lambda_s: 0.3, lambda_m: 0.4}
  no_symmetry:
    description: "mirror symmetry: no L_sym and no mirrored half-batch (paper) instead of lambda_sym [1, 0.067], mirror_batch 0.5"
    hyperparams: {lambda_sym: 0.0, mirror_batch: 0.0}
  no_critic_zoom:
    description: "critic input: the observation alone (paper) instead of e_x, e_b1 also at 10x, 18x"
    hyperparams: {critic_zoom: null}
  no_equivariant_yaw:
    description: "yaw actor: the plain MLP (paper) instead of its average over the heading mirror"
    hyperparams: {equivariant_actor: false}
  no_k_x_abs:
    description: "reward: no L1 position term (paper) instead of k_x_abs 3"
    hyperparams: {env_kwargs: {domain_randomization: true, alpha: 1.0}}
  alpha_paper:
    description: "integral leak: the paper's alpha 0.01 instead of 1 (the integrals leak in 100 s, not 1 s)"
    hyperparams: {env_kwargs: {domain_randomization: true, k_x_abs: 3.0}}
  half_updates:
    description: "a cheaper schedule (not a departure): one update every second env step (train_freq 2)"
    hyperparams: {train_freq: 2}
  critic_512:
    description: "critic width: the paper's [512, 512] instead of [128, 128]"
    hyperparams:
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[512, 512], optimizer_class=AdamW, q_offset=[90.0, 30.0])"
  paper:
    description: the paper's recipe at the same budget (every departure reverted; fp32, critics [512, 512])
    recipe: paper
