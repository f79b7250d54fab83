# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# SAC commanding a correction to the tuned SMC's torque (ActionMap "smc-residual"), the design,
# reward and selection of ppo_smc_residual.yml (whose comments give the reasons and the
# validation runs they were chosen on).
# Starting point: sac.yml (the shipped direct SAC's block, from the zoo's Pendulum-v1 block). Changed:
# - the action design, reward, gamma 0.995 and SelectBest of ppo_smc_residual.yml (every 20k
#   steps of this shorter run);
# - a linear actor (`pi: []`) as PPO's, with the critics of sac.yml at [128, 128];
# - policy ZeroActorSACPolicy: the actor's mean starts at zero, so that the deterministic policy
#   starts as exactly the tuned SMC, and SelectBest scores that step 0 too (its exploration
#   does not: SAC's noise and its first learning_starts steps of uniform random actions are
#   corrections of up to ±60 N·m on top of the SMC);
# - 4 copies with 2 gradient steps per 4 env steps, and 1.2e5 steps: a run fits in 10 minutes
#   of one core (after learning_starts, 290 env-steps/s here with another run on the other core).
# The robust recipe's changes (ppo_smc_residual_robust.yml: ±20% plants, smoothing 0.8, SelectBest
# on [tracking, mismatch-40%], here on 100 episodes each) did not carry over to SAC. Seed 0,
# 1000 validation episodes (seeds 1,700,000-999): 148 of them lost under mismatch-40% (this
# file's seed 0: 138), and a nominal steady RMSE 3.5x the tuned SMC's (this file's: 0.84x).
# Use: flexjoint train --algo sac --hyperparams baselines/hyperparams/sac_smc_residual.yml --out runs/sac-smc-residual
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
  gradient_steps: 2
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
