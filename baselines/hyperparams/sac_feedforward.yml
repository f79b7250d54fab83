# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# SAC commanding a correction to the nominal model's flatness feedforward (ActionMap "feedforward").
# Starting point: sac.yml (the shipped SAC's block, from the zoo's Pendulum-v1 block). Changed:
# - the action design, the reward (error 100, abs_error 100, velocity_error 10, no effort or
#   action-change term: they would penalize the model's part of the torque too), the penalty
#   change_weight 1 on the change of the correction, gamma 0.995 and the SelectBest selection on
#   validation episodes, all as in ppo.yml (with SelectBest every 10k steps of this shorter run);
# - a linear actor (`pi: []`) as PPO's, with the critics of sac.yml at [128, 128];
# - 1.5e5 steps (the shipped SAC's run length).
# Not tuned yet: no run of this block has been measured.
# Use: flexjoint train --algo sac --hyperparams baselines/hyperparams/sac_feedforward.yml --out runs/sac-feedforward
FlexibleJoint-v0:
  n_envs: 1
  n_timesteps: !!float 1.5e5
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: {pi: [], qf: [128, 128]}
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 10000, episodes: 20, metric: e1_rmse_after}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: feedforward, residual_torque: 20.0, expo: 0.0, smoothing: 0.0, change_weight: 1.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
