# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO on smc-residual trained for the benchmark's robustness conditions.
# Starting point: ppo_smc_residual.yml. Changed:
# - param_randomization: each training episode draws the plant's k, I, J and m uniformly in
#   ±20% of nominal, while the features and the SMC inside the action keep the nominal model,
#   as they do in the benchmark;
# - smoothing 0.8: the correction is low-passed, c = 0.8 c⁻ + 0.2 c(a) (baselines/rl/actions.py);
#   a zero actor is still exactly the tuned SMC;
# - SelectBest over two conditions, nominal tracking and mismatch-40%: the failed episodes of
#   both count first, then the geometric mean of the two medians of e1_rmse_geomean.
# How it was chosen: PPO runs of seed 0, 1.2M steps, each scored on 40 validation episodes
# (seeds 1,700,000-039) of each condition, as median paired ratios of the steady RMSE
# (failed episodes out of 40 in brackets when there were any):
#
#   training                                          | tracking / SMC | mismatch-40% / SMC, / LQR | noise / SMC, / LQR | TV / SMC
#   ±40%, noise, 2x disturbance, select mismatch-40%  | (the previous recipe: benchmark 39x nominal, 16x TV)
#   ±40%, 2x disturbance, select mismatch-40%         | 34.1  | 0.176, 0.38 | 2.22, 2.31 | 17.2
#   same, select [tracking, mismatch-40%, noise]      | 10.6  | 0.255, 0.495 | 1.23, 1.08 | 3.83
#   + change_weight 30                                | 3.46  | 0.457, 0.949 | 1.2, 1.18 | 2.45
#   + change_weight 100 (300: worse)                  | 6.42  | 0.361, 0.783 | 1.03, 0.875 | 1.95
#   ±40%, no 2x disturbance, change_weight 30         | checkpoints drift as above (geomean 2.4e-3 at best)
#   + smoothing 0.8                                   | 2.9   | 0.414, 0.834 | 0.912, 0.933 | 1.92
#   ±20%, select [tracking, mismatch-40%]             | 29.6  | 0.172, 0.378 | 2.18, 2.02 | 8.5
#   + smoothing 0.8 (this file)                       | 0.993 | 0.36, 0.714 | 0.584, 0.637 | 1.95
#
# Without smoothing every randomized run drifted, checkpoint after checkpoint, toward a
# correction that chatters (TV up to 17x the SMC's) and a larger nominal steady error; with it
# the selection score improved to the end. 0 of 40 episodes failed in every condition
# (tracking, mismatch-20%/40%, noise, torque-40Nm, dt-20ms). Under dt-20ms the steady RMSE was
# 25x the SMC's while the low-pass stepped at 0.8 per step at either period; defined in time
# (ActionMap.smoothing_period, 0.64 per 20-ms step), the five shipped runs reach 0.761x the SMC's
# and 0.263x LQR's there (200 validation episodes per run, seeds 1,700,000-199), trained at 10 ms.
# The failures left under mismatch-40% (11 of 1000 validation episodes, seeds 1,700,000-999, for
# the run of seed 0) are plants with k at 0.61-0.77 and I at 1.17-1.40 of nominal, which LQR and
# the tuned SMC lose too. Variants tried against that rate, seed 0, failures in the same 1000
# episodes: ±30% plants 10, ±40% plants 24, SelectBest on 100 episodes per condition 14; the
# blend-residual design in its place (this file with `design: blend-residual, residual_torque: 20.0,
# expo: 0.9`, 6.2 min) 59, about its base's rate: on those episodes the blend (lqr-smc-blend)
# loses 58, LQR 42, the tuned SMC 227 and this file's five runs 11, 11, 19, 10 and 11. Every one
# of those failures is a lost track (steady RMSE above 0.1 rad), none a divergence, and a stiffer
# loop loses fewer: LQR with q1 = 10, 30, 100, 300, 1000 (scripts/lqr_front.py's designs) loses
# 82, 62, 42, 33, 25 (one of the 25 diverged; python scripts/lqr_front.py --condition mismatch-40%
# --seeds 1700000:1701000 --q1 10 30 100 300 1000 --blend-q1 125 --agents).
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_smc_residual_robust.yml --out runs/ppo-robust
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 1.2e6
  policy: baselines.rl.policies.ZeroActorPolicy
  n_steps: 256
  batch_size: 512
  gae_lambda: 0.95
  gamma: 0.995
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  use_sde: true
  sde_sample_freq: 4
  normalize: {norm_obs: false, norm_reward: true}
  policy_kwargs:
    net_arch: {pi: [], vf: [256, 256]}
    log_std_init: -2.0
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_geomean, condition: [tracking, mismatch-40%]}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.8, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    param_randomization: {k: 0.2, I: 0.2, J: 0.2, m: 0.2}
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
