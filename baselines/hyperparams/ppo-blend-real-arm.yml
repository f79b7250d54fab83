# ppo-blend-real-arm: ppo-blend-residual trained under a real arm's effects, drawn per episode around the hardware-like preset's values.
# What was tried, on which validation episodes: docs/recipes/blend-residual.md#ppo-blend-real-arm
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 1.2e6
  policy: baselines.training.policies.ZeroActorPolicy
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
    - baselines.training.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_after, condition: hardware-like, limits: {torque_rms: 1.1}}
  env_wrapper:
    - baselines.training.wrappers.FeatureWrapper:
        action: {design: blend-residual, residual_torque: 5.0, expo: 0.5, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    substeps: 7  # RK4 resolves the largest friction drawn (scenarios._check_integrator)
    torque_slew_rate: 3333333.333333333
    velocity_measurement: backward-difference
    effect_randomization: {motor_coulomb_friction: [0.0, 7.5], input_delay: [0, 2], torque_lag: [0.0, 0.01], encoder_counts: [1024, 2048, 4096, 8192]}
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 200.0, action_change: 0.0, error_clip: 1.0}
