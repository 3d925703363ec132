# Ablations of the training recipe toward precise CTDE flight (benchmarks/reproduce.py --plan zoo_configs/ablation.yml).
# Every arm trains the reproduction's methods (zoo_configs/reproduce.yml) from their paper configs, with the
# budget's overrides, then the arm's; runs go to <runs-dir>/<arm>/<method>_seed<k>, and the report writes a
# table of mean +- s.d. per arm (ablation.md / ablation.json). docs/results.md says what each arm gave.
# An arm's hyperparams are the arm it names first (YAML anchor `&name`, merge key `<<: *name`) with the
# lines it lists replaced: what each arm changes is exactly what it writes out.
budgets:
  precision:                       # the issue's budget: at most 300k env steps, 3 seeds
    n_timesteps: 300000
    seeds: [0, 1, 2]
    hyperparams: &precision
      buffer_size: 300000          # never wraps in 300k steps
      mixed_precision: false       # bf16 cannot resolve Q near the goal (tests/test_precision.py)
      callback:                    # the short protocol every 10k steps keeps best_protocol_model.zip
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
  precision_150k:                  # half the steps, toward the 1 h aim: for arms that reach the goal early (n-step returns).
    n_timesteps: 150000            # the schedules are fractions of the run, so they end at 150k
    seeds: [0, 1, 2]
    hyperparams: *precision
arms:
  fp32_w256:
    description: >-
      The quick budget's recipe (lr 3e-4 -> 1e-6 and noise 0.3 -> 0.05 over the run) in fp32, with
      256-wide critics (3x the speed of 512 here in fp32).
    hyperparams:
      learning_rate: 3.0e-4
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[256, 256], optimizer_class=AdamW)"
  released_sched_kxabs3:
    description: >-
      fp32_w256 with the released code's schedules in steps (SGDR period 3.5M updates: the rate stays
      near 3e-4; noise 0.3 -> 0.05 over 5M steps: 0.285 at 300k) and a linear position term k_x_abs 3.
    hyperparams: &released
      learning_rate: 3.0e-4
      sgdr_kwargs: {eta_min: 1.0e-6, t0_updates: 3500000}
      noise_decay_steps: 5000000
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[256, 256], optimizer_class=AdamW)"
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0}
  gamma995_kxabs3:
    description: >-
      released_sched_kxabs3 with gamma 0.995: a 1 s horizon at 200 Hz instead of 0.5 s. Settling a 20 cm
      offset pays over 1-2 s, while the tilt it needs is charged at once by the linear k_b3 |e_b3| term.
    hyperparams:
      <<: *released
      gamma: 0.995
  anneal_kxabs3:
    description: >-
      released_sched_kxabs3 with the learning rate annealed over the run, 3e-4 -> 3e-5 by a cosine (SGDR
      without restart): at a constant 3e-4 the short protocol's final e_x swings between 7 and 21 cm
      from one evaluation to the next after 150k steps.
    hyperparams:
      <<: *released
      sgdr_kwargs: {eta_min: 3.0e-5, t0_fraction: 1.0}
  yaw_caps_si_kxabs3:
    description: >-
      released_sched_kxabs3 with the yaw agent's CAPS weights scaled to its action scale. The terms act on
      actions in [-1, 1]; the released code maps the yaw action to +-1 N m, this env to the motors' 0.258
      N m (docs/envs.md), so the same lambda weighs a given moment (0.258/1)^-2 = 15x as heavily. Here
      lambda_t, lambda_s, lambda_m of the yaw agent are the released 0.6, 0.3, 0.4 times 0.258^2 = 0.0666.
    hyperparams: &yaw_si
      <<: *released
      lambda_t: [0.6, 0.04]
      lambda_s: [0.3, 0.02]
      lambda_m: [0.4, 0.027]
  w128_yaw_si_kxabs3:
    description: >-
      yaw_caps_si_kxabs3 with 128-wide critics: 1.9x the training speed of 256 here (docs/benchmarks/
      recipe_speed.json), the lever toward 1 h per seed. The anchor (Eschmann et al.) trains 64-wide critics.
    hyperparams: &w128
      <<: *yaw_si
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW)"
  w128_yaw_si_anneal_kxabs3:
    description: >-
      w128_yaw_si_kxabs3 with the learning rate annealed over the run, 3e-4 -> 3e-5 by a cosine: at a
      constant 3e-4 its short protocol's final e_x swung between 4.5 and 50 cm from one evaluation to the
      next after 150k steps, so the final model was a draw.
    hyperparams: &w128_anneal
      <<: *w128
      sgdr_kwargs: {eta_min: 3.0e-5, t0_fraction: 1.0}
  w128_yaw_si_anneal_nols_kxabs3:
    description: >-
      w128_yaw_si_anneal_kxabs3 without the spatial term (lambda_s 0 for both agents), as the released
      actors were trained (ACC24's L_S perturbs the action, so it is inert). Ours perturbs the observation
      by caps_sigma 0.05 of its scale: 5 cm of position error (x_lim 1 m) and 9 deg of heading (pi), the
      size of the 5 cm / 6 deg floors the annealed arm settles at; a ridge on the policy's gain below them.
    hyperparams:
      <<: *w128_anneal
      lambda_s: [0.0, 0.0]
  w128_yaw_si_anneal_sigma01_kxabs3:
    description: >-
      w128_yaw_si_anneal_kxabs3 with the spatial term kept but its observation noise caps_sigma 0.05 -> 0.01
      (1 cm of position, 1.8 deg of heading): smooth over large changes of state, free to act on the
      last centimetres.
    hyperparams:
      <<: *w128_anneal
      caps_sigma: 0.01
  w128_yaw_si_anneal1e4_kxabs3:
    description: >-
      w128_yaw_si_anneal_kxabs3 with the cosine ending at 1e-4 instead of 3e-5. In every annealed run so
      far the heading error grew once the rate fell below about 5e-5 (seed 1: 2.1 deg at 170k, 6.6 deg at
      300k; lambda_s 0: 0.5 deg at 220k, 10 deg at 290k) while constant-rate runs ended at 0.8-1.8 deg.
    hyperparams: &w128_anneal1e4
      <<: *w128
      sgdr_kwargs: {eta_min: 1.0e-4, t0_fraction: 1.0}
  w128_yaw_si_anneal1e4_avg_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_kxabs3 whose final actor is the exponential average of its actors since
      150k steps (half-life 25k steps; sb3_quadmarl.callbacks.ActorAveragingCallback). The short
      protocol's final error still swings 3-16 cm between evaluations 10k steps apart; the average
      flies the centre of that swing. Training is the same as without it: the raw final model is
      kept as final_raw_model.zip and evaluated beside the average.
    hyperparams: &w128_anneal1e4_avg
      <<: *w128_anneal1e4
      callback:
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
        - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 25000, start_fraction: 0.5}
  w128_yaw_si_anneal1e4_avg_g995_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_kxabs3 with gamma 0.995: a 1 s horizon at 200 Hz instead of 0.5 s. Flown
      from rest on the goal, that arm's final models either hold a static offset (seed 1: 20 cm, the integral
      observation ignored) or fall into a lateral oscillation (seed 0's raw final: 1.5 s period, 15 cm rms). Closing an
      offset takes a tilt charged at once by k_b3 |e_b3| and pays later: the best bang-bang move from rest
      at 5 / 20 cm is worth 0.38 / 2.5 in Q at gamma 0.99 (Q up to 100), 1.4 / 8.0 at 0.995 (up to 200)
      and 4.8 / 26 at 0.998 (up to 500) (benchmarks/offset_value.py).
    hyperparams:
      <<: *w128_anneal1e4_avg
      gamma: 0.995
  w128_yaw_si_anneal1e4_avg_g998_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_g995_kxabs3 with gamma 0.998: a 2.5 s horizon, 25x the position gradient
      of 0.99, at the price of values up to 500 and noisier targets.
    hyperparams:
      <<: *w128_anneal1e4_avg
      gamma: 0.998
  w256_yaw_si_anneal1e4_avg_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_kxabs3 with 256-wide critics. Longer horizons made the late drift worse,
      not better (the gamma arms), as if the critic's value were too noisy near the goal for its action
      gradient to steer the last centimetres: at the settled point of a 256-wide critic at 140k, dQ/da
      pointed against the true one at 2 of 3 starts. The only final model so far that did not collapse
      (released_sched_kxabs3) had 256-wide critics.
    hyperparams:
      <<: *w128_anneal1e4_avg
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[256, 256], optimizer_class=AdamW)"
  w128_yaw_si_anneal1e4_avg_sym_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_kxabs3 with the mirror-symmetry term L_sym = D(pi(g o), rho(g) pi(o)) over
      the goal frame's vertical mirrors (sb3_quadmarl/envs/symmetry.py): three for the translation agent,
      the one that keeps the heading for the yaw agent. Flown from rest on the goal, that arm's final models
      hold a static offset of bias over gain: tau_1 = -0.124 at the goal over a position gain of 0.64 /m
      (seed 1, 19 cm) and -0.05 over 2.0 /m (seed 0, 2.5 cm); an equivariant actor commands tau = 0 and
      M3 = 0 there. The yaw weight is the translation one times 0.258^2, as for its CAPS terms.
    hyperparams: &w128_sym
      <<: *w128_anneal1e4_avg
      lambda_sym: [1.0, 0.067]
  w128_yaw_si_anneal1e4_avg_sym_mb05_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_kxabs3 with half of every sampled batch replaced by its y-mirror image
      (mirror_batch 0.5), a transition of the same MDP, so the critics learn the symmetry the actor is held
      to. At the settled point of that arm's seed-0 final model (4.6, 2.2, 3.3 cm off) the 128-wide critic's
      dQ/da points against the true one (cosine -0.42 at 3 of 3 starts) and its twins differ by 0.25 in Q;
      the 256-wide critic of w256 seed 0 points with it (cosines 0.29-0.57), its twins 0.023 apart
      (benchmarks/steady_state.py). Free in compute, unlike a wider critic.
    hyperparams: &w128_sym_mb05
      <<: *w128_sym
      mirror_batch: 0.5
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_kxabs3 whose critics also read e_x and e_b1 at 10x and 18x
      (critic_zoom: 10 cm and 10 deg span the unit range; sb3_quadmarl/common/zoom.py); the actors keep the
      paper's observation. At the settled headings of four final models (0.5-5.5 deg off, M3 within 0.003
      of 0) the true dQ/dM3 is +0.045 to +0.116 at every start and the yaw critic's is -0.063 to +0.102, of
      either sign: the critic smooths over the kink of the linear |e_b1| reward at the goal, 0.003-0.03 of
      its input's range, and the actor is left without a direction there.
    hyperparams: &w128_sym_mb05_zoom
      <<: *w128_sym_mb05
      critic_zoom: {e_x: 10, e_b1: 18}
  w128_yaw_si_anneal1e4_avg_sym_mb05_qmean_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_kxabs3 whose actors follow the mean of their agent's twin critics
      instead of the first (actor_q_mean). That arm meets the position target on 3 seeds (4.73 cm) and
      misses the heading (2.21 deg against 1.81): mid-turn (20-25 deg off, 0.2-0.3 s in) the true dQ/dM3 is
      -0.04 to -0.05 (turn on) and the first yaw critic's is -0.04 to +0.09 (brake), of the wrong sign at 7
      of 8 starts, so the yaw agent brakes early and the turn's first second costs 1.79 deg against the
      geometric controller's 1.62. The twins are initialized and fitted apart, so part of their errors
      cancels in the mean; one more critic forward pass per actor update.
    hyperparams:
      <<: *w128_sym_mb05
      actor_q_mean: true
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_tf2_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_kxabs3 (the precise recipe) with one gradient step every 2nd env
      step (train_freq 2) instead of every step: half the updates (145k instead of 290k) over the same 300k
      samples. That arm trains one seed in 1.45 +- 0.23 h here against the 1 h aim; an update every 2nd step
      ran 1.7x the env steps/s at 256 wide (docs/benchmarks.md). The schedules are in env steps or progress,
      so only the number of updates changes; policy_delay 3 counts updates, as in TD3.
    hyperparams:
      <<: *w128_sym_mb05_zoom
      train_freq: 2
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_kxabs3 (the precise recipe) with 3-step returns (n_steps 3,
      sb3_quadmarl/common/n_step.py): each critic target sums three of its agent's rewards before it
      bootstraps from s_{t+3} with gamma^3, so reward information crosses a 100-step horizon in a third of
      the hops, and the critic's own error enters the target discounted by gamma^3 instead of gamma. The
      yaw critic's dQ/dM3 has the wrong sign mid-turn at most starts (see the qmean arm), and that is where
      the heading target is missed (1.96 deg against 1.81). The actions after t are the behaviour policy's, noise
      included, so the return is biased toward it; over 15 ms (3 steps at 200 Hz) that bias is small.
      L_T still reads s_{t+1}.
    hyperparams: &n3
      <<: *w128_sym_mb05_zoom
      n_steps: 3
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qmean_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_kxabs3 whose actors follow the mean of their agent's twin
      critics (actor_q_mean, as the qmean arm). The n3 arm misses only the heading (2.42 deg at 150k), lost in
      the turn: on seed 1 the yaw critic's dQ/dM3 spans -0.21 to +0.25 where the true one is -0.03 to
      -0.04, of the wrong sign at 2 of 4 starts. The twins are fitted apart, so the mean halves the variance
      of the part of their errors that is independent.
    hyperparams:
      <<: *n3
      actor_q_mean: true
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qmeanyaw_kxabs3:
    description: >-
      The n3 + qmean arm with the twins' mean for the yaw agent alone (actor_q_mean [false, true]); the
      translation agent follows its first critic, as in the n3 arm. At 150k the twins' mean turned faster on
      both paired seeds (heading 2.30 / 2.01 deg against n3's 2.40 / 3.37) but seed 0's final model holds a
      static 8 cm offset flown from rest on the goal (benchmarks/hover_hold.py): tau_1 = +0.059 at the goal
      over a position gain of 1.37 /m, with the integral observation wound up to 0.98 m s and ignored, where
      n3's finals hold 1.4-1.6 cm with gains of 2.0-2.3 /m. The turn is the yaw agent's, the offset the
      translation agent's.
    hyperparams:
      <<: *n3
      actor_q_mean: [false, true]
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_kxabs3 whose critics fit Q - 90 (q_offset 90: a constant
      added to every Q-head's output, neither trained nor weight-decayed; sb3_quadmarl/common/precision.py).
      Near the goal both agents' values are 90-100, and what the actors need is a difference of 0.1-1 in
      them and a dQ/da of a few hundredths, which the critics must fit on top of carrying that level in
      their weights. Fitted by the same 128-wide net and AdamW, a function 92 + O(1) structure + a 0.03
      action slope is matched to an rms error of 0.015 with the offset against 0.12 without (0.13 with
      weight decay off), and its slope to 0.065 against 0.16, after 20k steps
      (benchmarks/value_offset_fit.py; tests/test_precision.py has a short version).
    hyperparams:
      <<: *n3
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_qmeanyaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_kxabs3 with the yaw agent alone on the mean of its twin
      critics (actor_q_mean [false, true]). The offset turned fastest on seeds 0 and 1 (1.78 / 1.98 deg) but
      seed 2's final model left 1.88 deg at 7 s; the twins' mean left 0.35 and 0.03 deg at 7 s on the two
      seeds it was run on, and for the translation agent it cost seed 0 its position (a static 8 cm offset).
    hyperparams:
      <<: *n3
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
      actor_q_mean: [false, true]
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_kxabs3 whose yaw actor is its [8, 8] MLP averaged over
      the mirror through the heading, M3(o) = (pi(o) - pi(g o)) / 2 (equivariant_actor [false, true];
      sb3_quadmarl/common/equivariance.py), so it commands M3 = 0 exactly where the heading is on the goal.
      Seed 2 of the offset arm settled 1.88 deg off: there its yaw actor is linear, M3 = -1.95 (e_b1 - 0.0104)
      - 0.42 (e_Ib1 - 0.0498) in the normalized observation, so it commands M3 = +0.041 at e_b1 = e_Ib1 = 0,
      and the leaky integral winds to 4.8 e_b1 and stops there; the heading critic's dQ/dM3 is +0.08 where the
      true one is -0.07 (benchmarks/steady_state.py --yaw), so nothing trains the bias away. L_sym (weight 0.067
      for yaw) asks for the same softly and did not hold it.
    hyperparams:
      <<: *n3
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
      equivariant_actor: [false, true]
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_a1_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_kxabs3 with the integrals' leak alpha 1 /s instead of
      the paper's 0.01 /s (a 1 s memory instead of 100 s; the observation's definition, so the protocol flies it too).
      The integral of the start's 30 deg turn is still there at 7 s, and the learned actors use it as integral
      control does: the final of the eqyaw arm's seed 2 commands M3 = -12.4 e_b1 - 2.5 e_Ib1 (normalized) near the
      goal, so with e_Ib1 wound up to +0.015 it holds -0.55 deg at 7 s, 8 of 8 starts on that side (the offset
      arm's seed 0: -0.1 deg, e_Ib1 +0.017), unwinding at 0.001 of the integral's range per second. The
      reward's -k_Ib1 |e_Ib1| is not why: at gamma 0.99 it is worth 0.5 % of what the held heading costs.
      With a 1 s memory the turn's integral is 0.2 % of itself at 7 s; a steady error still winds it to e / alpha.
    hyperparams:
      <<: *n3
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
      equivariant_actor: [false, true]
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0}
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_a1_kxabs3 without the yaw agent's magnitude term
      (lambda_m [0.4, 0] instead of [0.4, 0.027]). Fed e_Ib1 = 0 from 2 s on, the eqyaw arm's seed 2 holds 0.04 deg
      over 2-7 s instead of 0.62 and scores 2.01 deg, so what is left is the turn: in its first 0.25 s the learned
      yaw actors command a mean |M3| of 0.57 where the geometric controller saturates (0.83). L_M pulls M3 toward 0
      with 2 lambda_M M3 = 0.045 at M3 = 0.83, the size of the true dQ/dM3 mid-turn (0.04-0.05), and the critic's
      estimate of that is smaller still. The equivariant actor commands M3 = 0 on the goal without it.
    hyperparams: &lm0yaw
      <<: *n3
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
      equivariant_actor: [false, true]
      lambda_m: [0.4, 0.0]
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0}
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_ab1_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_kxabs3 with the heading integral's own leak
      alpha_b1 1 /s (a 1 s memory; the observation's definition, so the protocol flies it too); the position
      integral keeps the paper's 0.01 /s. With both leaks at 1 /s (the a1 arm) seed 2's short protocol turned to
      1.59-1.67 deg from 90k on, where the eqyaw arm read 2.3-2.7, but stayed 9-10 cm from the goal (final
      7.4-9.2 cm), where the eqyaw arm read 5-6: the position integral is what holds the hover thrust, with
      domain randomization moving it every episode.
    hyperparams:
      <<: *n3
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
      equivariant_actor: [false, true]
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha_b1: 1.0}
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_ep500_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_kxabs3 with 2.5 s training episodes (max_episode_steps 500,
      gym.make's time limit; evaluation keeps 10 s and the protocol 7 s) instead of 10 s. Every start
      turns the heading through up to 180 deg, and the turn is over within about 1 s, so a 10 s episode
      spends a tenth of its samples turning; four times as many starts put four times as many turns in
      the buffer. The n3 arm misses only the heading (2.42 deg against 1.81 at 150k), lost in the turn,
      where its yaw critic's dQ/dM3 has the wrong sign at most starts. Timeouts still bootstrap (SB3's
      handle_timeout_termination), so the return a state is worth does not change.
    hyperparams:
      <<: *n3
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, max_episode_steps: 500}
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_ep1000_kxabs3:
    description: >-
      The ep500 arm with 5 s training episodes (max_episode_steps 1000): twice the turns of 10 s, while
      each episode still holds 3-4 s near the goal, where the position integral winds to the value the
      protocol's 7 s flight reaches.
    hyperparams:
      <<: *n3
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, max_episode_steps: 1000}
  w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_hs02_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_kxabs3 with commanded-heading steps in its 10 s training
      episodes (heading_step_rate 0.2 per s: one every 5 s on average, each drawing the heading error anew
      as a start does, uniform in +-180 deg), so an episode holds three turns on average instead of one.
      Shorter episodes (the ep500 / ep1000 arms) sped the turn up: from 30 deg, seed 1's final model is
      14.1 / 12.0 deg off at 0.5 s against 17.0, and from 150 deg 30 / 44 deg at 1 s against 56. But
      its heading then drifted off, 4.2 -> 7.1 deg from 2 s to 7 s (ep500) where the 10 s arm holds 0.02:
      a hold longer than the training episode is not learned. Heading steps add turns and keep the
      episode. The protocol and the zoo's eval env fly without them.
    hyperparams:
      <<: *n3
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, heading_step_rate: 0.2}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k recipe) whose
      final model is its last actor, without ActorAveragingCallback. The callback only reads the actor, so
      both arms train the same run; at 150k the average lags: it flew worse than the run's last actor on 2 of
      3 seeds (final 4.12 / 4.87 / 4.56 cm against 3.56 / 3.00 / 4.83 raw), and on seed 1 the average missed
      the collapse rule (4.87 cm against a best-protocol 3.00, the last actor itself).
    hyperparams: &raw
      <<: *lm0yaw
      callback:
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyawpre_a1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with the
      yaw actor's group average taken before its tanh (equivariant_average pre_tanh): M3 = tanh((z(o) - z(g o)) / 2)
      instead of (tanh z(o) - tanh z(g o)) / 2. Exactly as equivariant. DTDE seeds 0 and 2 of the raw recipe learn
      the wrong turn in 20-30k steps and never leave it (38 and 100 deg): seed 2's [8, 8] net sits at tanh = -1 on
      a state and on its mirror image, so the output average is M3 = 0 with no gradient, though its critic's
      dQ/dM3 has the true sign (benchmarks/yaw_sweep.py). Before the tanh the images' pre-activations cancel to
      0, where tanh' = 1.
    hyperparams:
      <<: *raw
      equivariant_average: pre_tanh
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_hs05_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with a
      commanded-heading step every 2 s on average (heading_step_rate 0.5 /s, training only): about five turns per
      10 s episode instead of one. The recipe misses only PyBullet's 150 deg heading, lost mid-turn: flown from
      150 deg, the yaw critic's dQ/dM3 says brake at 0.9 and 1.2 s (psi 60 and 37 deg) on 4 of 4 starts where the
      return says turn harder (benchmarks/steady_state.py --yaw --yaw0 150), with a twin gap of 0.6-1.2 against a
      true |dQ/dM3| of 0.02: the turn is a tenth of the data. With the 1 s integral leak (a1) a new turn no
      longer inherits the last one's windup, which held the hs02 arm's heading off at the paper's leak.
    hyperparams:
      <<: *raw
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0, heading_step_rate: 0.5}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_tmw05yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) whose yaw
      critics bootstrap from 0.5 min + 0.5 mean of their target heads (target_min_weight [1.0, 0.5], WD3's blend)
      instead of the minimum; the translation critics keep it. Flown from 150 deg the raw recipe's yaw actor
      brakes from psi ~ 110 deg, where bang-bang brakes at 75, and its critic's dQ/dM3 says brake mid-turn where
      the return says turn harder, with twin heads 0.6-1.2 apart there against 0.1-0.25 at the goal. The minimum
      charges a state about half its heads' gap, so the rarely visited fast turn is valued low and the actor
      learns to avoid it; the blend halves that charge.
    hyperparams:
      <<: *raw
      target_min_weight: [1.0, 0.5]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_tmw0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_tmw05yaw_kxabs3 with the yaw critics bootstrapping
      from the mean of their target heads (target_min_weight [1.0, 0.0]): no charge for their disagreement at all,
      DDPG's target for the yaw agent with TD3's two heads.
    hyperparams:
      <<: *raw
      target_min_weight: [1.0, 0.0]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_lts0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with no
      CAPS smoothness on the yaw agent (lambda_t [0.6, 0.0], lambda_s [0.3, 0.0]); the translation agent keeps
      both. The fastest turn from 150 deg is bang-bang: M3 = -1 to the half-way heading, then +1, one switch.
      L_T charges that switch's step 2 lambda_T |da| = 0.16 in the actor's gradient, and L_S (observations
      perturbed by 0.05, 9 deg of e_b1) a switch sharper than its 9 deg blur, against a true |dQ/dM3| of
      0.02-0.05 mid-turn: both ask for a ramped brake that starts early, as the raw recipe's actor brakes from
      psi ~ 110 deg, not 75. At the goal the equivariant yaw actor already commands M3 = 0 exactly, so the
      hold needs no smoothness term to stay still there.
    hyperparams:
      <<: *raw
      lambda_t: [0.6, 0.0]
      lambda_s: [0.3, 0.0]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n5_qoff90_eqyaw_a1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with 5-step
      returns instead of 3 (n_steps 5), both agents. 3-step returns were the one lever so far that turned faster
      from 150 deg (PyBullet 150 deg heading 19.4 -> 16.9 deg at 300k, 3 seeds, ninth sitting); the recipe still
      misses that target by 0.6 deg, and its yaw critic is wrong mid-turn, where the value changes fastest and
      a 1.2 s turn is 240 bootstrap hops of 1 step, 80 of 3, 48 of 5. The return's bias toward the noisy
      behaviour policy grows with n: 25 ms at 200 Hz.
    hyperparams:
      <<: *raw
      n_steps: 5
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_ar975yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) whose yaw agent
      explores with noise correlated in time (noise_correlation [0.0, 0.975]: AR(1) per step, 0.2 s at 200 Hz, the
      same sigma 0.3); the translation agent keeps white noise. White noise at 200 Hz changes the yaw rate over 1 s
      by 2 % of what the same sigma held for that second does, so every turn in the replay is the policy's own turn
      to within 2 %, and the critic must read dQ/dM3 of a later or harder brake from one-step wiggles (true |dQ/dM3|
      0.02-0.05). With the heads' mean target (tmw0yaw) its critic is right along the turn at 15 of 16 points and the
      actor still brakes from psi ~ 90 deg (fifteenth sitting): the turns it could learn from are not in the data.
      Correlated over 0.2 s, it changes the yaw rate over 1 s by 19 % of that (sigma sqrt(2 T_c t)): turns that brake
      late or early are flown and stored.
    hyperparams:
      <<: *raw
      noise_correlation: [0.0, 0.975]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_ns033yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) whose yaw agent
      explores with a third of the noise (noise_scale [1.0, 0.333]: sigma 0.1 on M3, 0.3 on (f, tau)). With the
      noise correlated over 0.2 s (ar975yaw) both seeds ended further from the goal (8.17 / 6.06 cm against 3.56 /
      3.00), the yaw actor no longer saturated M3 at 0.3 s into the turn from 150 deg (-0.31 to -0.56 against -1),
      and the yaw critic's twins were 0.9-1.6 apart mid-turn: more heading disturbance made both agents worse.
      Less of it: at M3 = -1, noise of 0.3 clipped to the bound flies an average -0.88, so the stored saturated
      turns are 12 % weaker than commanded; with 0.1, 4 %.
    hyperparams:
      <<: *raw
      noise_scale: [1.0, 0.333]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqall_a1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) whose
      translation actor is equivariant too (equivariant_actor [true, true]: the paper's [16, 16] net averaged over
      the goal frame's 8 vertical mirrors, the square's group; its observation, action and reward never refer to
      the heading). The recipe's seeds settle where their translation actor's moment balances, and that point is
      off the goal's vertical by a different amount on every seed (benchmarks/steady_state.py, 10 starts, 10 s:
      horizontal (9.6, 5.0), (-3.4, -2.9), (-0.4, -0.1), (3.8, 1.0) cm on seeds 3-6; vertical 1.5-1.7 cm on all),
      with the actor's tau at the goal 0.02-0.05 off zero and the critic's dQ/dtau there of the wrong sign on seeds
      3 and 4 (cosine -0.74, -0.85 with the true one): the soft mirror term (lambda_sym) leaves a bias that nothing
      trains away. An equivariant actor commands tau = 0 wherever the state is its own mirror image, so with
      equivariant dynamics its unique settled point lies on the goal's vertical: the seed-to-seed spread of the
      horizontal offset, 0.4-10.8 cm, goes, and what is left is the vertical sag every seed shares.
    hyperparams:
      <<: *raw
      equivariant_actor: [true, true]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqall_ab1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqall_a1_lm0yaw_kxabs3 with the position integral back at the
      paper's leak (alpha 0.01 /s) and the heading integral's own leak at 1 /s (alpha_b1), as the ab1 arm. With the
      translation actor equivariant its seeds settle on the goal's vertical, but 2.3-6.0 cm below the goal, the
      thrust at the goal 0.07-0.16 under hover (seeds 3, 4): with a 1 s memory the integral of a 6 cm sag is
      0.06 m s, 0.006 of its observation's scale, too weak a signal to hold the hover thrust; at 0.01 /s it grows
      until the offset goes. The heading keeps its 1 s memory, which ended the windup of the start's turn.
    hyperparams:
      <<: *raw
      equivariant_actor: [true, true]
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 0.01, alpha_b1: 1.0}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_ab1_lm0yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with the
      position integral at the paper's leak (alpha 0.01 /s), the heading integral's kept at 1 /s (alpha_b1): the
      eqall_ab1 arm without the equivariant translation actor. With eqall_ab1 the raw recipe's slowest seeds (3, 4)
      ended 4.90 and 3.01 cm from the goal (raw 11.33, 6.66), at their best-protocol models, but turned slower
      (2.16 and 2.45 deg at 30 deg against 1.82 and 1.71); eqall alone turned slower too on 3 seeds of 4. The
      integral at 0.01 /s removes a horizontal offset as it removes the sag, so this arm asks whether it alone
      gives the position, with the raw recipe's translation actor and its turn.
    hyperparams:
      <<: *raw
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 0.01, alpha_b1: 1.0}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_ml30_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) trained with
      motors that lag their commands by 30 ms (motor_time_constant 0.03, first order, a training option: the
      protocol's training env keeps the paper's instant motors), the lag of PyBullet's realistic preset. The
      recipe's seeds turn from 150 deg 1.1-1.5 deg slower in realistic PyBullet than in the training env (seeds
      3-6: 17.6 / 17.8 / 14.5 / 16.8 against 18.7 / 18.9 / 16.0 / 18.2), and that heading target is the one
      the recipe misses (16.61 deg on its 3 published seeds against 16.0): a near-bang-bang turn planned for
      instant motors brakes late on lagging ones. Trained on lagging motors, the policy learns to brake in time.
      Measured (docs/results.md, twentieth sitting): it does not; trained on the lag, seeds 0 and 1 still lose 0.64 deg
      of the turn on lagging motors, as untrained ones do, and seeds 0-3 turn from 30 deg slower (2.30 against 1.65).
    hyperparams:
      <<: *raw
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0, motor_time_constant: 0.03}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_avg75_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) whose final
      actor is the exponential average of its actors from 75 % of the run on (half-life 20k steps;
      ActorAveragingCallback), for the precision budget's 300k steps. At 300k the raw recipe's slow seeds 3 and 4
      reached the goal (4.74 / 4.61 cm against 11.33 / 6.66 at 150k) and turned from 150 deg in PyBullet in
      16.30 / 16.39 deg (18.7 / 18.9 at 150k), but their final models were 1.46x / 1.28x their best-protocol
      models: with the learning rate still 1e-4 at the end (below about 5e-5 the heading error grows), the
      short protocol swings 3.4-6.5 cm over the last 100k steps and the last update is one draw from that swing.
      The average flies its centre without lowering the rate; at 150k it lagged a policy still improving
      (avg arm), here it starts at 225k. The raw last actor is kept as final_raw_model.zip and flown beside it.
    hyperparams:
      <<: *raw
      callback:
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
        - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 20000, start_fraction: 0.75}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_avg75tr_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_avg75_kxabs3 averaging the translation agent's actor
      only (ActorAveragingCallback agents [0]); the yaw agent flies its last actor. In the avg75 runs (seeds 0-2) the
      average flew closer to the goal than the last translation actor on every seed (4.27 / 4.06 / 3.17 cm against
      4.70 / 4.59 / 3.52) and turned from 150 deg in PyBullet slower than the last yaw actor on every seed (17.44 /
      16.71 / 16.84 deg against 16.34 / 16.36 / 16.08), and each agent alone decides its metric (benchmarks/mix_actors.py:
      either agent swapped moves its own figure and leaves the other's within 0.03). The callback only reads the actor,
      so this arm trains the avg75 runs exactly and its final models are those runs' translation average with their last
      yaw actor: mix_avgtrans_rawyaw_ctde_seed*.json in docs/results/precision_avg300k (not trained as such).
    hyperparams:
      <<: *raw
      callback:
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
        - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 20000, start_fraction: 0.75, agents: [0]}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_rf25_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with a
      quarter of every batch drawn from the transitions whose heading error exceeds 10 deg (replay_focus e_b1
      above 0.0556, fraction 0.25). The recipe misses only PyBullet's 150 deg heading, lost mid-turn, where the
      yaw critic's dQ/dM3 has the wrong sign (says brake at psi 60 and 37 deg from 150) with twin heads 0.6-1.2
      apart against a true |dQ/dM3| of 0.02: late in training a turn is about 9.5 % of the data (the raw
      recipe's 300k actor flown with its exploration noise), so the batch gives it about 32 % instead. Heading
      steps (hs05) gave more turns but started them with wound integrals and lost the hold; this keeps the data
      and changes only where the fit is weighted.
    hyperparams:
      <<: *raw
      replay_focus: {field: e_b1, above: 0.0556, fraction: 0.25}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_ya16_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with the
      yaw actor [16, 16] wide, the translation actor's width, instead of the paper's [8, 8]. Flown from 150 deg
      the recipe's yaw actor brakes by psi ~ 90 deg where bang-bang brakes at ~72, and it does so even where
      its critic's dQ/dM3 says turn harder along the whole turn (tmw0yaw, fifteenth sitting); more of the batch
      on turns (rf25) did not move it and cost the hold. One net of 8 tanh units a layer must hold the heading
      to a fraction of a degree and place a sharp switch on (psi, r) mid-turn; this asks whether its width
      is what makes it compromise.
    hyperparams:
      <<: *raw
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [16, 16]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0)"
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_hz100_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) trained at
      100 Hz (training_dt 0.01, a training option: the protocol flies at 200 Hz) with 10 s episodes (1000 steps) and
      the temporal smoothness weights a quarter of the recipe's (lambda_t [0.15, 0.01]: L_T is a squared difference of
      consecutive actions, twice as far apart in time, so this is the same smoothness per second). gamma stays 0.99 a
      step: a 1 s horizon, the same value scale (q_offset 90). The recipe misses only PyBullet's 150 deg heading, lost
      where the yaw actor brakes early; at 200 Hz one step's M3 moves the yaw return by 0.02-0.05 where the critic's
      dQ/dM3 is off by 0.05-0.1, and an actor trained against its frozen critic on its own turns alone turns no
      faster (twenty-third sitting). An action held twice as long with the horizon in steps fixed should move the
      return more (an argument, not measured), and the first second of each episode, the turn, is twice the share of
      the data. Measured (docs/results.md, twenty-third sitting): it turns slower on every seed (PyBullet 150 deg
      19.97 deg against 16.61 on seeds 0-2), flown at 100 Hz as at 200 Hz, and loses the 30 deg targets (5.64 cm /
      2.09 deg against 3.80 / 1.59).
    hyperparams:
      <<: *raw
      lambda_t: [0.15, 0.01]
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0, training_dt: 0.01, max_episode_steps: 1000}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_adv_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with the yaw
      agent's twin critics advantage-decomposed (policy_kwargs critic_advantage [false, true]): Q_2,k(s, a) =
      V_2,k(s, a_1) + h_2,k(s, a) - h_2,k(s, a_1, M3 = 0), V a head of its own that does not read M3 (Baird's
      advantage updating; Tallec et al. 2019: at a short control period the action's share of Q shrinks with it).
      Flown from 150 deg the recipe's yaw critic says brake mid-turn (dQ/dM3 of the wrong sign at psi 60 and 37 deg,
      its twins 0.6-1.2 apart) where one step's M3 moves the return by 0.02-0.05; in one MLP every step that fits
      the value's error also moves dQ/dM3. Decomposed, V takes the value's error and h only the action's effect.
      The yaw critic costs twice the heads (the train step 1.8x here). Measured (docs/results.md, twenty-fourth
      sitting): worse on every seed (5.28 cm / 49.3 deg at 30 deg against 3.80 / 1.59, two collapses, seed 2 in a yaw
      trap); its dQ/dM3 mid-turn is 10-100x the true one with a random sign, as on the regression stand-in
      (benchmarks/value_offset_fit.py --slope-only: the value as close, dQ/da 3x worse). Not adopted.
    hyperparams:
      <<: *raw
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0, critic_advantage=[False, True])"
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_utd2_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with two
      gradient steps per env step (gradient_steps 2; policy_delay counts updates, so the actors update twice as often
      too). Flown from 150 deg, the recipe's yaw critic's dQ/dM3 mid-turn is 0.1-0.6 against a true 0.01-0.06, of the
      true sign at 35-44 % of 32 points over 2 seeds at 300k, and its target critic (a Polyak average of it) or the mean
      of its twins no better (twenty-fifth sitting): the error is the fit's, not a fluctuation in time. Half the
      updates (tf2, eighth sitting) cost the position and not the turn; this asks whether twice as many buy the turn.
      Measured (docs/results.md, twenty-fifth sitting; seeds 0 and 1): worse than the raw recipe's same seed in
      every condition (6.09 cm / 1.89 deg at 30 deg against 3.28 / 1.48, PyBullet 150 deg 19.31 deg against 16.28),
      both collapsed (1.29x, 1.57x), 1.07 CPU h a seed. Seed 2 stopped at 80k (checkpointed): no third seed can bring
      the mean to 16.0 deg. Not adopted.
    hyperparams:
      <<: *raw
      gradient_steps: 2
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_b512_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with batches of
      512 instead of 256: the same number of updates, each on twice the samples (mirror_batch mirrors half of each).
      Two gradient steps per env step (utd2, twenty-fifth sitting) fitted the yaw critic's slope no better and widened
      its twins' gap mid-turn; this asks whether a less noisy gradient per update does better than more updates. On
      the regression stand-in, batches of 1024 fit dQ/da a little better (rms error 0.015 against 0.019 at target
      noise 0.3, twenty-fourth sitting). Measured (docs/results.md, twenty-fifth sitting; seeds 0 and 1): worse than
      the raw recipe's same seeds (4.45 cm / 1.88 deg at 30 deg against 3.28 / 1.48, PyBullet 150 deg 18.13 deg against
      16.28), no collapse, 0.80 CPU h a seed. Not adopted.
    hyperparams:
      <<: *raw
      batch_size: 512
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_sp1yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with a penalty
      on the yaw critics' action slope (critic_action_penalty [0, 1]: each yaw head's loss gains mean_b (dQ/dM3)^2).
      Mid-turn from 150 deg the recipe's yaw critic's dQ/dM3 is 3-9x the true one with the true sign at chance, and
      the mirror drive the equivariant yaw actor follows no better (twenty-fifth and twenty-sixth sittings). Refitted
      offline on a run's own buffer (benchmarks/critic_refit.py, case slope_penalty_1), the penalized critic's drive
      has the true sign at 81 % of 32 points with an rms error of 0.028 (fit seed 0; plain fits 47-69 %, rms
      0.16-0.24): the slope the TD targets support survives, the spurious one shrinks (docs/results.md,
      twenty-seventh sitting; fit seed 1: 9 %, rms 0.088 against plain's 56 %, 0.160). The translation agent's critics
      stay the recipe's. Measured (docs/results.md, twenty-seventh sitting; seeds 0-2): PyBullet 150 deg 20.11 deg
      against the raw recipe's 16.61, 4.43 cm / 2.92 deg at 30 deg against 3.80 / 1.59 (the heading target lost), one
      collapse (seed 1, 1.62x), PyBullet's position better (5.97 cm at 150 deg against 7.03), 0.87 CPU h a seed.
      Trained, the penalized yaw critic's drive points the wrong way mid-turn and its slope at the goal is flattened
      (seed 0: 0.006 against a true -0.167). Not adopted.
    hyperparams:
      <<: *raw
      critic_action_penalty: [0.0, 1.0]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kw0_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) trained without
      the yaw reward's rate term (env_kwargs k_W3 0: r2 = max(0, 1 - (k_b1 |e_b1| + k_Ib1 |e_Ib1|) / (k_b1 + k_Ib1)); the
      protocol's metric is the errors, not the reward). The reward's optimal turn hardly moves without it (12.70 deg
      against 12.66 at gamma 0.99, twenty-third sitting; 13.06 against 12.71 at 0.98), but every step of a turn pays
      k_W3 e_W3^2 at once for spinning, while what the turn gains comes later, where the yaw critic's action slope is
      at chance: the trained critics' mirror drive mid-turn points to braking at 59-77 % of the points (the 300k
      recipe's, twenty-sixth sitting; the slope-penalty arm's, twenty-seventh). This asks whether the turn brakes
      later when the one immediate reason to brake is gone; the hold keeps the CAPS terms and the heading integral.
      Measured (docs/results.md, twenty-seventh sitting; seeds 0 and 1): PyBullet 150 deg 16.85 deg against the raw
      recipe's same seeds' 16.28, 6.74 cm / 1.58 deg at 30 deg against 3.28 / 1.48 (the position target lost), both
      collapsed (1.45x, 1.56x), 0.45 CPU h a seed. Seed 2 not run. Not adopted.
    hyperparams:
      <<: *raw
      env_kwargs: {domain_randomization: true, k_x_abs: 3.0, alpha: 1.0, k_W3: 0.0}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_lnyaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) with the yaw
      agent's twin critics layer-normalized (policy_kwargs critic_layer_norm [false, true]: Linear -> LayerNorm ->
      ReLU at each hidden layer, as in DroQ's and CrossQ's critics). Flown from 150 deg the recipe's yaw critic's
      dQ/dM3 mid-turn has the true sign at chance (41 % of 46 points), 3-4x the true magnitude, its twins drifting
      0.5-2.3 apart; neither more updates per sample (utd2) nor more samples per update (b512) fitted it better
      (twenty-fifth sitting). Normalized hidden layers keep the units' scale fixed as the value's error is fitted,
      which in DroQ and CrossQ is what lets a critic take many updates without drifting. The translation agent's
      critics stay the recipe's, which meet the 30 deg targets. Measured (docs/results.md, twenty-sixth sitting;
      seeds 0-2): PyBullet 150 deg 16.98 deg against the raw recipe's 16.61, 6.47 cm / 1.66 deg at 30 deg against
      3.80 / 1.59, all three collapsed, 0.75 CPU h a seed; its critics' dQ/dM3 has the true sign more often (63 %
      of 48 points) but the mirror drive the equivariant yaw actor follows does not (50 %). Not adopted.
    hyperparams:
      <<: *raw
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=90.0, critic_layer_norm=[False, True])"
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g98yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3 (the precise_150k_raw recipe) whose yaw
      critics learn with a discount of their own (agent_gamma [0.99, 0.98]: a 0.25 s horizon at 200 Hz instead of
      0.5 s) and a value offset at their own scale (q_offset [90, 45]: r2 / (1 - gamma) is about 50 at the goal). The
      recipe misses only PyBullet's 150 deg heading, braked too early mid-turn. Training at 100 Hz (a 1 s horizon,
      twenty-third sitting) braked earlier still, on every seed: a longer horizon in seconds gives an earlier brake,
      so this tries the shorter one on the yaw agent alone. The yaw reward's optimal turn hardly moves with it (12.71
      deg at 0.98 against 12.66 at 0.99, benchmarks/reward_optimal_turn.py), and a turn's later gain weighs more
      against the value's scale: the critic must resolve the turn's 0.1-1 % of a value half as large, from returns
      that reach half as far. The translation agent keeps 0.99, which holds the 30 deg position. Measured
      (docs/results.md, twenty-eighth sitting; seeds 0-4, each paired with the raw recipe's): the training env's
      150 deg turn faster on all five seeds (15.37 deg on the mean against 16.36), PyBullet's on three (17.06
      against 17.48; seeds 0-2 16.45 against 16.61), the 30 deg heading worse on all five (1.83 against 1.66),
      the position no worse (5.41 cm against 5.88), one collapse in five (as raw), 0.58 CPU h a seed. Not adopted.
    hyperparams: &g98yaw
      <<: *raw
      agent_gamma: [0.99, 0.98]
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=[90.0, 45.0])"
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g98yaw_caps05yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g98yaw_kxabs3 with the yaw agent's CAPS weights
      halved (lambda_t [0.6, 0.02], lambda_s [0.3, 0.01]). At gamma 0.98 the yaw values are about half as large as
      at 0.99, and so is the action gradient the yaw actor follows (the true median |dQ/dM3| mid-turn 0.021), while
      L_T and L_S keep their weights: relative to the critic's pull they doubled. The g98yaw arm held the 30 deg
      heading 0.17 deg worse than the raw recipe on five paired seeds; halving the weights restores the raw
      recipe's balance of the actor's loss at the new value scale. A two-seed screen (seeds 0 and 1). Measured
      (docs/results.md, twenty-eighth sitting): the hold back (1.67 deg at 30 deg against g98yaw's 1.79, same seeds),
      the turn slower (PyBullet 150 deg 16.98 against 16.66), 6.28 cm at 30 deg, seed 0 collapsed. Not adopted.
    hyperparams:
      <<: *g98yaw
      lambda_t: [0.6, 0.02]
      lambda_s: [0.3, 0.01]
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_avg75tr_g98yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g98yaw_kxabs3 (the yaw critics at a discount of
      their own, agent_gamma [0.99, 0.98], q_offset [90, 45]) as the precise_300k recipe trains: 300k steps (the
      precision budget), the translation actor averaged from 225k (the avg75tr arm's callback). The two levers
      that each moved PyBullet's 150 deg turn, put together: the 300k steps took the raw recipe's last yaw actors there from 17.48 to 16.29 deg on
      five seeds (16.25 on the recipe's three), and gamma 0.98 sped the training env's turn on five seeds of five
      (by 1.0 deg on the mean, 0.4 of it kept in PyBullet), at 0.17 deg of the 30 deg hold, which the 300k recipe
      holds at 1.57 deg against the paper's 1.81. Neither alone meets 16.0. Measured (docs/results.md, twenty-ninth
      sitting; seeds 0-2, each paired with precise_300k's): 3.48 cm / 1.58 deg at 30 deg, no collapse (0.89-0.99x),
      0 crashes, PyBullet 150 deg 16.23 deg against 16.25 (seeds 0 and 2 faster, 15.50 / 15.79, seed 1 slower,
      17.40), 1.31 CPU h a seed. Seeds 3 and 4 (thirtieth sitting): 15.49 and 16.17 deg against the raw recipe's
      300k 16.30 / 16.39, so 16.07 deg over five seeds (precise_300k's five 16.29), faster on four of five paired
      seeds, 3.43 cm / 1.60 deg at 30 deg, no collapse, 0 crashes in 2000. Not adopted: 0.07 deg short.
    hyperparams:
      <<: *g98yaw
      callback:
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
        - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 20000, start_fraction: 0.75, agents: [0]}
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g97yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g98yaw_kxabs3 one step further: the yaw critics at
      gamma 0.97 (a 0.17 s horizon at 200 Hz) with the value offset at that scale (q_offset [90, 30]; r2 / (1 - gamma)
      is about 33 at the goal). Going from 0.99 to 0.98 sped the training env's 150 deg turn on five seeds of five (by
      1.0 deg on the mean) at 0.17 deg of the 30 deg hold; at 300k steps the hold had 0.23 deg left to the paper's
      1.81 (1.58 deg, twenty-ninth sitting). The geometric controller with a softened position loop and a braking
      yaw law turns from 150 deg in realistic PyBullet in 15.32 deg at 7.39 cm, the learned policies' 7-8 cm
      (benchmarks/heading_floor.py, thirtieth sitting), so 16.0 is not the vehicle's floor: the learned turn brakes early. A
      three-seed screen at 150k (seeds 0-2, paired with the g98yaw arm's and the raw recipe's). Measured
      (docs/results.md, thirtieth sitting): every CTDE target met on the three seeds, PyBullet 150 deg 7.65 cm /
      15.69 deg (each seed under 16.0: 15.77, 15.96, 15.33; g98yaw's same seeds 16.45, raw 16.61), 5.46 cm /
      1.76 deg at 30 deg (thin: seed 2 at 9.22 cm; raw 3.80 / 1.59), 0 crashes, no collapse, 0.48 CPU h a seed.
      DTDE seeds 0-2: 7.05 / 7.05 / 9.20 / 8.96 cm, so with the raw SARL the ordering holds. No seeds 3-4 yet.
    hyperparams:
      <<: *g98yaw
      agent_gamma: [0.99, 0.97]
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=[90.0, 30.0])"
  w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_avg75tr_g97yaw_kxabs3:
    description: >-
      w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g97yaw_kxabs3 (yaw critics at gamma 0.97,
      q_offset [90, 30]) as the precise_300k recipe trains: 300k steps (the precision budget), the translation actor
      averaged from 225k (the avg75tr arm's callback). At 150k the g97yaw arm met every CTDE target on seeds 0-2,
      but its seeds 3 and 4 end 6.85 and 6.19 cm from the goal (five seeds 5.88 cm) and seed 3 trails its
      best-protocol model 1.38x (thirty-first sitting): the 150k translation agent's end position is a draw. At
      300k with the late average the same translation agent ended 3.43 +- 0.09 cm over five seeds without a collapse
      (the g98yaw arm at 300k), so this arm asks whether the 0.97 turn and that hold add up. Seeds 0-2, each
      paired with the avg75tr_g98yaw arm's. Measured (docs/results.md, thirty-first sitting, run in the
      thirty-second): 3.62 cm / 1.68 deg at 30 deg (3.31-3.92 cm), 0 crashes, but PyBullet 150 deg 7.64 cm /
      16.10 deg (15.68, 15.63, 16.97; at 150k the same seeds 15.77, 15.96, 15.33; g98yaw at 300k 16.23), and seed 2
      ends 1.30x its 290k snapshot (3.64 against 2.79 cm), 1.26 CPU h a seed. Not adopted: the longer run keeps
      the hold and loses the turn's margin.
    hyperparams:
      <<: *g98yaw
      agent_gamma: [0.99, 0.97]
      policy_kwargs: "dict(actor_net_archs=[[16, 16], [8, 8]], critic_net_arch=[128, 128], optimizer_class=AdamW, q_offset=[90.0, 30.0])"
      callback:
        - sb3_quadmarl.callbacks.ProtocolEvalCallback: {eval_freq: 10000, n_starts: 10}
        - sb3_quadmarl.callbacks.ActorAveragingCallback: {halflife_steps: 20000, start_fraction: 0.75, agents: [0]}
