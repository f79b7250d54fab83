# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO commanding a correction to the tuned SMC's torque (ActionMap "smc-residual":
# u = u_smc + 20 N·m · a, u_smc the law of SlidingModeController with TUNED_10MS_GAINS on the
# nominal model): residual policy learning on top of the paper's controller.
# Starting point: ppo.yml (the shipped PPO's block, itself from the zoo's Pendulum-v1 block; its
# comments say what was changed for this plant). Changed:
# - the action design smc-residual instead of feedforward (same 20 N·m and change_weight 1);
# - policy ZeroActorPolicy (baselines/rl/policies.py): the linear actor's weights and bias start
#   at zero, so that the first policy is exactly the tuned SMC (tests/test_actions.py,
#   tests/test_inference.py check it bit for bit);
# - expo 0.9: c(a) = 0.1 a + 0.9 a³, 2 N·m per unit of action near zero and still 20 N·m at a = 1.
#   Inside the SMC's boundary layer a constant 1 N·m of residual moves e1 by B/(K α1) = 0.89 mrad,
#   ten times the SMC's steady error. With expo 0 (one run of 600k steps, seed 0) the selected policy's median
#   steady RMSE on the manifest's 20 validation episodes was 0.29 mrad, 3.2x the tuned SMC's
#   0.093 mrad (also with an odd actor, OddZeroActorPolicy: 0.29 mrad);
# - 6e5 steps instead of 2.4e6. One run of this file (seed 0, 2443 env steps/s, 246 s wall on
#   one core with OMP_NUM_THREADS=1), medians over validation seeds 1,500,000..1,500,019 (the
#   manifest's; SelectBest chose step 266,240 on seeds 1,000,000..1,000,019), against the tuned
#   SMC on the same seeds: RMSE e1 0.0384 rad (SMC 0.0684), steady RMSE 0.089 mrad (0.093),
#   RMS torque 6.20 N·m (5.63), TV(u)/s 24.0 (19.0), no failure. One training seed, no benchmark
#   episode: not a result of the recipe yet. Measured by
#   OMP_NUM_THREADS=1 flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_smc_residual.yml \
#     --eval-seeds 20 --seed 0 --out runs/ppo-smc-residual
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_smc_residual.yml --out runs/ppo-smc-residual
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 6.0e5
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_after}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 20.0, expo: 0.9, smoothing: 0.0, change_weight: 1.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
