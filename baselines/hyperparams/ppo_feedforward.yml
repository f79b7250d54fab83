# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO commanding a correction to the nominal model's flatness feedforward (ActionMap
# "feedforward"): the same block as ppo.yml, which trained the shipped PPO agent and keeps its
# name because that agent's manifest names it. ppo.yml's comments give its starting point (the
# zoo's Pendulum-v1 block) and what was changed for this plant.
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_feedforward.yml --out runs/ppo-feedforward
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 2.4e6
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
  normalize: {norm_obs: false, norm_reward: true}
  policy_kwargs:
    net_arch: {pi: [], vf: [256, 256]}
    log_std_init: -2.0
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_after}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: feedforward, residual_torque: 20.0, expo: 0.0, smoothing: 0.0, change_weight: 1.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
