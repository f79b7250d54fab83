# PPO on FlexibleJoint-v0, in the style of rl-baselines3-zoo's hyperparams/ppo.yml.
# Starting point: the zoo's Pendulum-v1 block (n_steps 1024, gae_lambda 0.95, gamma 0.9,
# n_epochs 10, ent_coef 0.0, learning_rate 1e-3, clip_range 0.2, use_sde True,
# sde_sample_freq 4, normalize true). Changed for this plant:
# - observations are already scaled features (baselines/features.py): no observation
#   normalization, only the reward's;
# - the agent commands a correction to the nominal model's flatness feedforward, not the
#   torque (`action`, docs/rl_on_this_plant.md): 20 N·m at full action, an expo curve for
#   fine corrections near zero, a low-pass with factor 0.5, and a penalty (weight 10) on the change of
#   the correction instead of the env's effort and action-change terms (which would
#   penalize the feedforward too). Commanding the torque directly, PPO learned to bang
#   between the limits (5.5x the SMC's RMS torque);
# - the reward weighs the absolute error as much as the squared one (precision near zero)
#   and the velocity error 100x more than before (it damps the joint's 2.3 Hz mode);
# - gamma 0.995 (2 s of horizon at 10 ms) and a linearly decaying learning rate: with a
#   constant one, runs past ~1M steps drifted away from their best policy.
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: 1.2e6
  policy: MlpPolicy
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
  normalize_reward: true
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -2.0
  action: {design: feedforward, residual_torque: 20.0, expo: 0.8, smoothing: 0.5, change_weight: 10.0}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
