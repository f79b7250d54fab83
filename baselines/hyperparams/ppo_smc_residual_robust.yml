# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO on smc-residual trained under domain randomization, for the benchmark's robustness conditions.
# Starting point: ppo_smc_residual.yml. Changed (env_kwargs, and the selection):
# - param_randomization: each training episode draws the plant's k, I, J and m uniformly in
#   ±40% of nominal (the benchmark's mismatch-40% condition), while the features and the SMC
#   inside the action keep the nominal model, as they do in the benchmark;
# - observation_noise: the std of the benchmark's `noise` condition (1e-3 rad, 1e-2 rad/s on
#   x1, x2, x3, x4), on every training episode;
# - disturbance: twice the nominal bound (the benchmark's disturbance-x2), on every episode;
# - SelectBest scores the steady RMSE on validation episodes of mismatch-40%.
# Not in this file: the 20 ms control period (dt-20ms), since one training env has one dt.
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_after, condition: mismatch-40%}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
    param_randomization: {k: 0.4, I: 0.4, J: 0.4, m: 0.4}
    observation_noise: [1.0e-3, 1.0e-2, 1.0e-3, 1.0e-2]
    disturbance: {random: {bound: 0.8}}
