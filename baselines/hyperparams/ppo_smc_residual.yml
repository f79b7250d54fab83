# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO commanding a correction to the tuned SMC's torque (ActionMap "smc-residual":
# u = u_smc + 60 N·m · c(a), u_smc the law of SlidingModeController with TUNED_10MS_GAINS on the
# nominal model): residual policy learning on top of the paper's controller.
# Starting point: ppo.yml (the feedforward PPO's block, itself from the zoo's Pendulum-v1 block;
# its comments say what was changed for this plant). Changed:
# - the action design smc-residual instead of feedforward, 60 N·m at full action, expo 0.95
#   (c(a) = 0.05 a + 0.95 a³: 3 N·m per unit of action near zero, for the steady state, and the
#   authority of a fast transient at |a| near 1);
# - policy ZeroActorPolicy (baselines/rl/policies.py): the linear actor's weights and bias start
#   at zero, so that the first policy is exactly the tuned SMC (tests/test_actions.py and
#   tests/test_inference.py check it bit for bit), and SelectBest scores that step 0 too;
# - the reward's logarithmic error term (log_error 2 at 50 µrad, near the SMC's steady error),
#   which makes a steady error worth as much in a return as the transient; the env's effort
#   term (100) on the whole torque; training penalties on the correction's change
#   (change_weight 3) and size (size_weight 20);
# - SelectBest on e1_rmse_geomean, √(whole-episode RMSE · steady RMSE), which weighs the
#   transient and the steady state alike;
# - 1.2e6 steps.
# How it was chosen: one run each (seed 0, 1.2e6 steps), scored on 40 validation episodes
# (seeds 1,700,000..1,700,039), median ratios paired per episode. Columns: whole-episode
# RMSE / LQR's, steady RMSE / the tuned SMC's, RMS torque and TV(u)/s / the tuned SMC's.
#   20 N·m, expo 0.9, no log term, selection on RMSE       1.33  1.78  1.10  1.41
#   60 N·m, expo 0.95, the same                            0.85  2.15  1.62  3.07
#     without the reference features                       0.86  7.57  1.26  1.94
#     with size_weight 5                                   0.86  3.08  1.32  2.04
#   + log term, selection on the geometric mean            0.89  0.70  1.65  3.60
#     + size_weight 5                                      0.87  0.54  1.60  3.22
#     + size_weight 20, change_weight 3                    0.88  0.72  1.29  1.89
#     + size_weight 5, change_weight 3, effort 300         1.15  0.81  1.13  1.62
#     + size_weight 50, change_weight 3                    0.99  0.81  1.16  1.63
#     + size_weight 20, change_weight 3, effort 100        0.90  0.74  1.19  1.64   <- this file
# Later runs from this file against its RMS torque (the tuned SMC's ×1.1 is a target; LQR spends
# ×1.08), the same columns:
#     effort 300                                           1.02  1.16  1.14  1.54
#     effort 1000                                          1.09  1.73  1.21  1.72
#     change_weight 30                                     1.15   -    1.17   -
#     smoothing 0.8 (200 episodes, seeds 1,700,000-199)    1.13  0.89  1.09  1.21
#     this file's shipped runs 0 and 1 (the same 200)      0.86, 0.84  0.79, 0.87  1.24, 1.26  1.81, 1.97
# Each of them either keeps the RMSE below LQR's or brings the torque to 1.1x, not both.
# With the 20 N·m design and selection on the steady RMSE (600k steps), both training seeds
# that finished (0 and 1) shipped their step 0, the SMC itself: no checkpoint beat its steady error.
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_smc_residual.yml --out runs/ppo-smc-residual
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 1.2e6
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_geomean}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 60.0, expo: 0.95, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 100.0, action_change: 0.0, error_clip: 1.0}
