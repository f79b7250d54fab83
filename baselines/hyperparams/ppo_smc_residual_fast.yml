# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# The fast recipe: ppo_smc_residual.yml in under two minutes of one core.
# Starting point: ppo_smc_residual.yml, whose five runs reached most of their validation score
# within their first two minutes (docs/images/learning_curves.png). Changed: 32 copies of the
# native vector env with rollouts of 128 steps (the same 4096 samples per update, stepped in
# larger batches), 4e5 steps at a constant learning rate of 3e-4, with SelectBest every 50k
# steps as there.
# Tried first (five runs, validation only): 64 copies, rollouts of 64 steps, batches of 1024,
# 5 epochs and a learning rate of 1e-3 over 4e5 steps, 32-44 s per run. Two of the five runs never
# beat their step 0 and the other three held 2.7-3x the SMC's steady error. Next, with the
# learning rate decaying linearly (lin_3.0e-4) over 5e5 steps, five runs
# (78-86 s each): two shipped their step 0 (the SMC), three beat the SMC's whole-episode RMSE
# with 1.4-2.8x its steady error on their manifests' validation episodes.
# Then a constant learning rate (3e-4, not decaying to zero over the run) and 4e5 steps. With the
# decaying rate over 5e5 steps, seeds 0 and 1 shipped their step 0; at a constant rate both beat
# the SMC's validation score by 3.7e5 steps (1.8e-3 and 1.5e-3 against its 2.09e-3; 1.3e-3 at
# 4.8e5). A constant rate is the same run at any length, so 4e5 steps is that run cut where it
# fits two minutes here (105-121 s with another run on the other core). Seed 0 at 4e5 steps
# keeps its checkpoint at 53k steps (1.65e-3); on 200 validation episodes (seeds
# 1,700,000-199), median paired ratios: whole-episode RMSE 0.40x the tuned SMC's, steady RMSE
# 2.15x, RMS torque 1.17x, TV(u)/s 1.56x. With the effort weight at 300 the runs learned
# slower (seed 0's best 2.0e-3, seed 1's 2.16e-3 at 3.2e5 steps); at 200, three of five runs
# (a sweep of seeds 0-4) shipped their step 0. This file's five runs, 200 validation episodes
# each, IQM of paired ratios to the tuned SMC: RMSE 0.452, steady RMSE 1.11, RMS torque 1.23,
# TV(u)/s 1.84; the decaying rate's five had 0.665, 1.15, 1.07, 1.25 with two at step 0.
# Then SelectBest on 100 episodes, not 20 (as ppo_direct_linear.yml): the same training, so
# seeds 1-4 keep the same checkpoints, bit for bit; seed 0 keeps its checkpoint at 373k steps
# (1.98e-3 on the 100 episodes, against 2.01e-3 for the one at 53k). On the 200 validation
# episodes, seed 0's median steady RMSE is 1.38e-4 (53k: 2.01e-4), 1.49x the five runs' median
# (2.18x before); the five: RMSE 0.46, steady 1.10, torque 1.23, TV(u)/s 1.87 (IQM of paired
# ratios to the tuned SMC; flexjoint compare --policies smc-tuned lqr ppo-fast --conditions
# tracking --seeds 1700000:1700200).
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_smc_residual_fast.yml --out runs/ppo-fast
FlexibleJoint-v0:
  n_envs: 32
  n_timesteps: !!float 4.0e5
  policy: baselines.rl.policies.ZeroActorPolicy
  n_steps: 128
  batch_size: 512
  gae_lambda: 0.95
  gamma: 0.995
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: 3.0e-4
  clip_range: 0.2
  use_sde: true
  sde_sample_freq: 4
  normalize: {norm_obs: false, norm_reward: true}
  policy_kwargs:
    net_arch: {pi: [], vf: [256, 256]}
    log_std_init: -2.0
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 100, metric: e1_rmse_geomean}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
