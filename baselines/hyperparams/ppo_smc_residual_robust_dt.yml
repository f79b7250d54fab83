# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO on smc-residual trained for the benchmark's robustness conditions and its two control periods.
# Starting point: ppo_smc_residual_robust.yml (its comments give the runs it was chosen on). Changed:
# - ControlPeriods [0.01, 0.02]: the benchmark's control periods (tracking and dt-20ms). flexjoint
#   train runs 8 of the 16 copies at 10 ms and 8 at 20 ms; the zoo draws each episode's period.
#   The features' ∫e1 dt integrates at each copy's own period.
# How it was measured: seeds 0-4 of this file (flexjoint sweep) against the five shipped runs of
# ppo_smc_residual_robust.yml, 200 validation episodes per run and condition (flexjoint compare
# ... --conditions tracking mismatch-40% noise dt-20ms --seeds 1700000:1700200), IQM of paired
# ratios of the steady RMSE over runs x episodes:
#
#   training                 | tracking / SMC | mismatch-40% / SMC, / LQR | noise / SMC, / LQR | dt-20ms / SMC, / LQR | TV / SMC
#   10 ms only (robust.yml)  | 1.47           | 0.409, 0.804              | 0.714, 0.717       | 19.2, 5.7            | 2.16
#   10 and 20 ms (this file) | 2.92           | 0.503, 0.982              | 0.924, 0.921       | 1.07, 0.423          | 1.65
#
# At 20 ms the steady error falls 18x, to the tuned SMC's and below LQR's; the price is at 10 ms:
# twice the nominal steady error, and under mismatch-40% and noise LQR's steady error is matched,
# no longer beaten (2 of 1000 mismatch-40% episodes lost track; 0 elsewhere). The worst run's
# nominal steady RMSE is 2.32x the five runs' median (the robust recipe's: 1.38x). Not shipped:
# the robust recipe's targets and the seed spread hold only without it: one linear correction of
# these features serves both periods by a compromise. A run takes 6.7-7.2 min (2,767-2,993
# env-steps/s, two runs at once).
# These runs predate ActionMap.smoothing_period: their filter stepped at 0.8 at either period.
# With the low-pass defined in time (0.8 per 10 ms, 0.64 per 20-ms step), the robust recipe's
# shipped runs, trained at 10 ms only, reach 0.761 / 0.263 (dt-20ms / SMC, / LQR) on the same
# episodes with every 10 ms figure above unchanged, which leaves this twin nothing to trade for.
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_smc_residual_robust_dt.yml --out runs/ppo-robust-dt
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
    - baselines.rl.wrappers.ControlPeriods: {periods: [0.01, 0.02]}
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.8, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    param_randomization: {k: 0.2, I: 0.2, J: 0.2, m: 0.2}
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
