# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# ppo_adaptive_smc_residual_robust.yml trained under a randomized actuator limit as well: half the
# episodes run with the torque clipped at a limit drawn uniformly in 30-60 N·m (TorqueLimits,
# baselines/rl/features.py), and nothing else changed (tests/test_zoo.py checks it). The
# question it asks: does a correction that has met saturation in training lose fewer of the
# torque-40Nm episodes where the limit binds? It does not. Two runs (seeds 0, 1) lost 104 of 258
# of the 129 validation episodes where smc-adaptive saturates, against 80 for the shipped robust
# runs 0-1 (steady error 1.48 and 1.24 times smc-adaptive's), and held 1.10-1.21 times their
# steady error under tracking, mismatch-40% and noise. Not shipped; docs/rl_on_this_plant.md
# has the commands.
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_adaptive_smc_residual_robust_limits.yml --out runs/ppo-adaptive-robust-limits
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
        action: {design: adaptive-smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.8, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true, identified: true}
        torque_limits: {share: 0.5, low: 30.0, high: 60.0}
  env_kwargs:
    param_randomization: {k: 0.2, I: 0.2, J: 0.2, m: 0.2}
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
