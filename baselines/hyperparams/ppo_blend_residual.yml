# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO commanding a small correction to the LQR + SMC blend (ActionMap "blend-residual":
# u = u_blend + 5 N·m · c(a), u_blend the law of BlendedController with TUNED_BLEND on the
# nominal model: LQR far from the tuned SMC's sliding surface, the SMC on it). The blend already
# holds LQR's transient (0.963x its RMSE) and nearly the SMC's steady error (1.01x) at 1.09x the
# SMC's torque; the agent's job is the last few percent, without spending torque.
# Starting point: ppo_smc_residual.yml (its block, reward, penalties and 1.2e6 steps). Changed:
# - the action design blend-residual, 5 N·m at full action, expo 0.5 (c(a) = 0.5 a + 0.5 a³:
#   2.5 N·m per unit of action near zero);
# - the env's effort weight 200 (100 there);
# - SelectBest on the steady RMSE (e1_rmse_after), within 1.1x the tuned SMC's median RMS torque
#   on the same 20 validation episodes (limits).
# How it was chosen: one run each (seed 0, 1.2e6 steps, SelectBest as in this file unless said),
# scored on 200 validation episodes (seeds 1,700,000..1,700,199), IQM of per-episode paired ratios.
# Columns: whole-episode RMSE / LQR's, steady RMSE / the tuned SMC's, RMS torque and TV(u)/s /
# the tuned SMC's. No run lost an episode.
#   the blend itself (every run's step 0)                           0.963  1.01   1.09  1.33
#   60 N·m, expo 0.95, effort 100 (ppo_smc_residual.yml's design),
#     selection on e1_rmse_geomean, its final model                 0.751  0.804  1.33  1.87
#   20 N·m, expo 0.9, effort 100                                    0.921  0.881  1.14  1.49
#     the same with the torque limit at 1.05 (step 0 outside it)    1.21   1.51   1.11  1.46
#   10 N·m, expo 0.5, effort 100                                    0.912  0.744  1.13  1.41
#     effort 200                                                    0.940  0.808  1.12  1.39
#     effort 300                                                    0.942  0.942  1.12  4.84
#     effort 200, size_weight 100                                   0.959  0.853  1.10  1.40
#    5 N·m, expo 0.5, effort 200                                    0.980  0.905  1.09  1.32   <- this file
#      size_weight 100: no checkpoint beat step 0 (the blend) on the selection's steady RMSE
#      effort 300                                                   0.998  0.893  1.09  1.33
#      effort 400                                                   1.000  0.880  1.09  1.31
# With 60 N·m and effort 300 to 1000 the runs lost most validation episodes (torque collapse).
# The correction's authority sets the torque: every design trades RMSE for torque along LQR's own
# front (docs/rl_on_this_plant.md), and only the smallest keeps the blend's 1.09x while it
# brings the steady error below the SMC's. Picked as the lowest torque among the runs that met
# every target of the best learned policy on these episodes.
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_blend_residual.yml --out runs/ppo-blend-residual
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_after, limits: {torque_rms: 1.1}}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: blend-residual, residual_torque: 5.0, expo: 0.5, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 200.0, action_change: 0.0, error_clip: 1.0}
