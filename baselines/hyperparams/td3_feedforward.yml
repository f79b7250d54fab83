# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# TD3 commanding a correction to the nominal model's flatness feedforward (ActionMap "feedforward").
# Starting point: td3_smc_residual.yml, the TD3 recipe that was tuned on validation episodes
# (its comments list the runs), with only the action design changed: the agent corrects the
# flatness feedforward by up to 20 N·m (as ppo.yml), with no SMC inside, and the reward has no
# effort term (it would penalize the feedforward's part of the torque too, as in ppo.yml). Its
# throughput settings (4 copies, 2 gradient steps per step), the zero-start actor (so that step 0
# is the feedforward alone), the penalties on the correction and the SelectBest selection on
# validation episodes are the residual recipe's. No further choice was made for this design.
# Measured with flexjoint sweep, seeds 0-1, on 20 validation episodes (the selected checkpoint's
# e1_rmse_geomean; the tuned SMC scores 0.0021 there): seed 0 kept its step 0, the feedforward
# alone (19 of 20 failed; no checkpoint did better), seed 1 reached 0.051 (0 failed), 8-8.5 min
# per run at 313-334 env-steps/s. Not shipped: far from the smc-residual recipes.
# Use: flexjoint train --algo td3 --hyperparams baselines/hyperparams/td3_feedforward.yml --out runs/td3-feedforward
FlexibleJoint-v0:
  n_envs: 4
  n_timesteps: !!float 1.6e5
  policy: baselines.rl.policies.ZeroActorTD3Policy
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.995
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.3
  policy_kwargs:
    net_arch: {pi: [], qf: [128, 128]}
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 20000, episodes: 20, metric: e1_rmse_geomean}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: feedforward, residual_torque: 20.0, expo: 0.0, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
