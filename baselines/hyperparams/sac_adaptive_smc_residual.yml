# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# SAC commanding a correction to the adaptive SMC's torque (ActionMap "adaptive-smc-residual":
# u = u_smc(x, reference; θ̂) + 60 N·m · c(a), the law of SlidingModeController with
# TUNED_10MS_GAINS on the model θ̂ = (a, k/I, k/J, 1/J) that
# baselines.controllers.identification.CoefficientEstimator identifies online; a zero action is
# the benchmark's smc-adaptive, bit for bit, tests/test_adaptive_smc.py).
# It is sac_smc_residual.yml with three things changed and nothing else (tests/test_zoo.py
# checks it): the base; the features' e3 and e4, computed on the same identified model
# (features: identified: true); and one gradient step per env-step call (gradient_steps: 1,
# where the twin takes 2), which halves the training cost. With 2 steps a run took 9.2-11.7
# min, the gradient steps most of it; with 1, 4.9-6.4 min. Chosen on validation episodes
# (seeds 1,870,000-199, runs 0-1 of each, `flexjoint compare`, IQM): 2 steps against 1 gave a
# steady RMSE of 7.2e-5 and 9.0e-5 rad on tracking, 4.0e-4 and 1.0e-4 under mismatch-40%,
# 8.6e-4 and 8.5e-4 under noise, and 8 of 400 episodes lost under torque-40Nm each.
# That file's comments say how its other settings were chosen, on validation episodes.
# Training runs on the nominal plant; the identification is what carries the residual to
# mismatched plants. On the nominal model's features it did not: under
# mismatch-40% the correction lost 33-55 of 1,000 validation episodes that smc-adaptive holds
# (docs/rl_on_this_plant.md).
# Use: flexjoint train --algo sac --hyperparams baselines/hyperparams/sac_adaptive_smc_residual.yml --out runs/sac-adaptive-residual
FlexibleJoint-v0:
  n_envs: 4
  n_timesteps: !!float 1.2e5
  policy: baselines.rl.policies.ZeroActorSACPolicy
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: {pi: [], qf: [128, 128]}
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 20000, episodes: 20, metric: e1_rmse_geomean}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: adaptive-smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true, identified: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
