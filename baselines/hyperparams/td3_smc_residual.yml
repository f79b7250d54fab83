# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# TD3 commanding a correction to the tuned SMC's torque (ActionMap "smc-residual"), the design,
# reward and selection of ppo_smc_residual.yml (whose comments give the reasons and the
# validation runs they were chosen on).
# Starting point: td3.yml (the shipped direct TD3's block, from the zoo's Pendulum-v1 block). Changed:
# - the action design, reward, gamma 0.995 and SelectBest of ppo_smc_residual.yml (every 20k
#   steps of this shorter run);
# - a linear actor (`pi: []`) as PPO's, with the critics of td3.yml (there [400, 300]) at [128, 128];
# - policy ZeroActorTD3Policy: the actor (and its target) start at zero, so that the policy
#   starts as exactly the tuned SMC, and SelectBest scores that step 0 too (the first
#   learning_starts steps are uniform random corrections);
# - exploration noise of std 0.3 on the action, before the expo curve (2.4 N·m of correction
#   at a = 0.3). With td3.yml's 0.1 (0.36 N·m through the curve) five runs of 1.6e5 steps
#   explored too little: one shipped its step 0, the SMC itself, and the manifests' validation
#   RMSE e1 of the others was 0.030-0.042 rad; with 0.3, 0.026-0.035 rad, every run past step 0;
# - 4 copies with 2 gradient steps per 4 env steps, and 1.6e5 steps: a run fits in 10 minutes
#   of one core.
# Use: flexjoint train --algo td3 --hyperparams baselines/hyperparams/td3_smc_residual.yml --out runs/td3-smc-residual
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
        action: {design: smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
