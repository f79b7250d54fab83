# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO on smc-residual trained for the benchmark's robustness conditions and its two control periods.
# Starting point: ppo_smc_residual_robust.yml (its comments give the runs it was chosen on). Changed:
# - ControlPeriods [0.01, 0.02]: the benchmark's control periods (tracking and dt-20ms). flexjoint
#   train runs 8 of the 16 copies at 10 ms and 8 at 20 ms; the zoo draws each episode's period.
#   The features' ∫e1 dt integrates at each copy's own period.
# How it was chosen: seed 0 of this file against seed 0 of ppo_smc_residual_robust.yml, 200
# validation episodes per condition (flexjoint compare ... --conditions tracking mismatch-40%
# noise dt-20ms --seeds 1700000:1700200), IQM of paired ratios of the steady RMSE:
#
#   training                 | tracking / SMC | mismatch-40% / SMC, / LQR | noise / SMC, / LQR | dt-20ms / SMC, / LQR | TV / SMC
#   10 ms only (robust.yml)  | 1.0            | 0.403, 0.802              | 0.586, 0.603       | 25.8, 7.86           | 2.29
#   10 and 20 ms (this file) | 1.31           | 0.513, 1.0                | 0.623, 0.625       | 0.827, 0.307         | 1.58
#
# At 20 ms the steady error falls 31x, below the tuned SMC's and LQR's; the price is under
# mismatch-40%, where LQR's steady error is matched, no longer beaten. 0 of 200 failed in each
# condition (tracking, mismatch-40%, noise, dt-20ms). A run takes 5.9 min (3,421 env-steps/s,
# with another run on the other core).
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
