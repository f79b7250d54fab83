# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO on FlexibleJoint-v0, in the style of rl-baselines3-zoo's hyperparams/ppo.yml.
# Starting point: the zoo's Pendulum-v1 block (n_steps 1024, gae_lambda 0.95, gamma 0.9,
# n_epochs 10, ent_coef 0.0, learning_rate 1e-3, clip_range 0.2, use_sde True,
# sde_sample_freq 4, normalize true). Changed for this plant (docs/rl_on_this_plant.md):
# - a linear actor (`pi: []`: the action's mean is an affine function of the features) with
#   an MLP critic. The features are the SMC's error coordinates, scaled, so the policy is a
#   learned linear state feedback. MLP actors of 2 x 256 held a steady error of 4.5-20 mrad
#   in fourteen variants; the linear one holds about 1 mrad at the SMC's torque;
# - `SelectBest` (the `callback`): every 50k steps the deterministic policy is scored on 20 validation
#   episodes (validation seeds 1,000,000+), and the checkpoint with the lowest median steady RMSE is shipped.
#   The steady error wanders by 10x between checkpoints while the return barely moves;
# - observations are already scaled features (baselines/rl/features.py): no observation
#   normalization, only the reward's (`normalize`);
# - the agent commands a correction to the nominal model's flatness feedforward, not the
#   torque (the wrapper's `action`): 20 N·m at full action, linear, with penalties on the
#   change and the size of the correction instead of the env's effort and action-change terms (which
#   would penalize the feedforward too). Commanding the torque directly, PPO learned to bang
#   between the limits (5.5x the SMC's RMS torque);
# - the reward weighs the absolute error as much as the squared one (precision near zero)
#   and the velocity error 10x the squared error (it damps the joint's 2.3 Hz mode);
# - gamma 0.995 (2 s of horizon at 10 ms) and a linearly decaying learning rate: with a
#   constant one, runs past ~1M steps drifted away from their best policy;
# - SelectBest on 100 episodes, not 20 (as ppo_smc_residual_fast.yml): the training is the same,
#   only the choice among its checkpoints is better measured. On 200 validation episodes per run
#   (flexjoint compare --policies smc-tuned lqr ppo --conditions tracking --seeds 1700000:1700200),
#   IQM of paired ratios to the tuned SMC over the five runs: steady RMSE 4.64 (with 20 episodes
#   9.77), RMSE 0.491 (0.497), RMS torque 1.19 (1.24), TV(u)/s 1.62 (1.91); 0 of 1000 episodes
#   lost track (7); worst run / median steady RMSE 2.08 (1.96);
# - `StopAt` ends each run at the first rollout start at or after 1.275M steps (1,277,952), while
#   n_timesteps 2.4e6 still sets the learning rate's schedule: run for 2.4M steps, the five
#   seeds' SelectBest chose checkpoints at 0.64M-1.22M steps (on validation episodes), so the
#   second half changed no shipped policy and only cost time (10.4-12.2 min per run then). The
#   stopped run is the first half of the 2.4M one to the bit (tests/test_train.py), and so are its
#   selection and weights: the five runs of the recipe without the next item's changes, retrained
#   with it (flexjoint sweep --algos ppo --seeds 0:5 --cpus 2), kept their sha256, in 6.1-7.3 min
#   per run at 2,919-3,476 env-steps/s;
# - the reward's logarithmic error term (log_error 2 at 50 µrad, as the smc-residual recipes) and
#   their penalties on the correction (change_weight 3 instead of 1, size_weight 20). Chosen on
#   validation: five runs of each (flexjoint sweep --algos ppo --seeds 0:5 --cpus 2), 200
#   validation episodes per run (seeds 1,700,000-199), IQM of paired ratios to the tuned SMC. The
#   rule, fixed before looking: worst run / median steady RMSE at most 2, the steady RMSE no worse,
#   and RMSE, torque and TV within 5 % of the recipe without the changes:
#
#     recipe                                     steady  RMSE   torque  TV(u)/s  spread  min per run
#     without them (the runs shipped before)     4.64    0.491  1.19    1.62     2.09    6.1-7.3
#     + the log term                             2.41    0.505  1.33    2.25     2.31    6.8-8.0
#     + the log term + the penalties (this file) 2.18    0.505  1.15    1.41     1.74    5.7-8.6
#
#   0 of 1000 episodes lost in each. The shipped runs are this file's five (2,467-3,710 env-steps/s).
# Tried before the log term and the penalties, each against the recipe without them:
# Shorter, on validation: 1.2e6 steps (the learning rate decaying to 0 there; every
# shipped run's checkpoint is from before 1.23e6 steps), five runs (flexjoint sweep --seeds 0:5
# --cpus 1), 4.6-4.9 min each at 4,057-4,383 env-steps/s. On the same 200 episodes per run:
# steady RMSE / SMC 7.65 (then: 4.64), RMSE / SMC 0.506 (0.491), RMS torque 1.15 (1.19),
# TV(u)/s 1.50 (1.62), 0 of 1000 lost; worst run / median steady 3.6 (2.08). Not taken.
# A finer selection grid, tried on seed 1 (the recipe's worst run, whose selected checkpoint
# scores 0.00082 rad): SelectBest every 8192 steps (two rollouts) instead of 50000, 158
# checkpoints through 1.278M steps (flexjoint train --seed 1, 8.7 min). Its best 100-episode
# median was 0.00097 rad at 1,007,616 steps: no checkpoint on that grid beat the 50k grid's, so
# the spread is the runs', not the grid's. Not taken.
# A smaller critic, tried on validation: vf [128, 128], everything else as here, seeds 0 and 1
# (flexjoint sweep --cpus 2, on a machine where both took 24.3-24.4 min at 1,635-1,646
# env-steps/s). Their selected checkpoints' median steady RMSE on the 100 SelectBest episodes was
# 0.00116 and 0.00192 rad, where that recipe's five runs selected 0.00030-0.00082. Stopped after
# those two and not taken.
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 100, metric: e1_rmse_after}
    - baselines.rl.callbacks.StopAt: {timesteps: 1275000}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: feedforward, residual_torque: 20.0, expo: 0.0, smoothing: 0.0, change_weight: 3.0, size_weight: 20.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
