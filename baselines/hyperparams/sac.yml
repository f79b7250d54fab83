# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# SAC commanding the torque directly (ActionMap "direct", a 2 x 128 MLP actor): the recipe of the
# shipped `sac` agent and the default of `flexjoint train --algo sac`. It is the `direct` entry of
# the recipe matrix (tests/test_zoo.py), so there is no separate sac_direct.yml.
# Starting point: the zoo's Pendulum-v1 block (n_timesteps 2e4, learning_rate 1e-3, defaults
# otherwise). Changed for this plant: gamma 0.99 (100 steps of 10 ms per second of horizon),
# [128, 128] networks (twice the gradient steps per second of [256, 256] on one CPU thread), and
# the reward of the first ppo.yml with a 10x heavier action-change weight (100), which brought
# the torque and chattering to the SMC's level.
# Throughput for five seeds within 10 min per run: 8 copies of the env and one gradient step per
# vector step (one per 8 env-steps). The five shipped runs, two side by side, ran at 679-777
# env-steps/s, so 4e5 steps (5e4 gradient steps) took 8.6-9.8 min (their manifests;
# python scripts/learning_curves.py). SelectBest keeps the checkpoint, every 4e4
# steps, with the fewest failed validation episodes, then the lowest median e1_rmse_geomean.
# The single run shipped before (n_envs 1, a gradient step per env-step, 1.5e5 steps, no
# selection) took 16.8 min at 149 env-steps/s. On the selection's 20 validation episodes (seeds
# 1,000,000-019) it lost 1 at a median e1_rmse_geomean of 0.044 rad; this file's block with 20
# selection episodes, seed 0, reached 2 failed at 0.050 (2.4e5 steps, 5 min) and 0 failed at
# 0.053 (4.8e5), the failures moving between 0 and 4 from checkpoint to checkpoint, hence 50
# selection episodes here. The tuned SMC scores 0.0021 there: pure RL with an MLP is far from it.
# Tried, not taken: a 50 N·m torque range (env_kwargs max_torque 50, as ppo_direct_linear.yml).
# The five runs of this file's 100 N·m range lost 11, 34, 26, 0 and 5 of 100 benchmark episodes,
# 49 of the 76 by divergence. With 50 N·m, seed 0 lost 0 or 1 of the 50 selection episodes at
# every checkpoint from 1.6e5 steps on (3 to 11 at 100 N·m). Its five runs (flexjoint sweep
# --algos sac --hyperparams FILE --seeds 0:5 --cpus 2, FILE this file with max_torque 50; 9.0-11.3
# min per run) were judged twice, each time by a rule set before the runs:
#  1. On the sweep's validation episodes (30 per run, seeds 1,700,000-029): fewer failed than the
#     100 N·m runs' 22 of 150, at an IQM RMSE within 5% of theirs. 4 of 150 failed, but at an IQM
#     RMSE of 0.0607 rad against 0.0546 (1.11x; over the episodes that did not fail): not taken.
#  2. That bound left out the 100 N·m runs' hardest episodes, so the second rule weighs both at
#     once: on validation episodes not used before (seeds 1,800,000-199, 1,000 per recipe;
#     flexjoint compare --conditions tracking --seeds 1800000:1800200), fewer failed and a median
#     e1 RMSE over all 1,000, a failed episode counting as the worst, no higher. 29 failed against
#     109 (per run 0, 4, 17, 3, 5 against 16, 53, 36, 0, 4), but at a median of 0.0561 rad against
#     0.0555 (1.01x): not taken. Over the episodes that did not fail, its IQM RMSE is 0.0566
#     against 0.0517, RMS torque 8.35 against 7.17 N·m and TV(u)/s 77 against 91 N·m/s.
# The second rule moved td3.yml to 50 N·m. Here it is the lead still: far fewer lost episodes for
# a slightly slower transient. A probe of the next step: 50 N·m with the effort and action-change
# weights quartered (0.25 and 25, the same penalty per N·m, as ppo_direct_linear.yml did), seeds
# 0 and 1 (flexjoint sweep --algos sac --hyperparams FILE --seeds 0:2 --cpus 2, FILE this file with
# those weights and max_torque 50; 11.4-11.7 min per run on a machine then at 580 env-steps/s): selected checkpoints at 1 and 0 of 50 failed and a median e1_rmse_geomean of
# 0.024 and 0.028 rad (unquartered: 0 and 0 failed, 0.045 and 0.047); on the sweep's 60
# validation episodes 2 failed and per-run median steady RMSEs of 0.0185 and 0.0246 rad
# (unquartered 0.0406 and 0.0409). Not yet over five seeds, nor judged by a rule.
# Tried before, seed 0: with ppo_direct_linear.yml's pure-RL design (a linear zero-start actor,
# its reward with effort 1 and action-change 10, SelectBest on 100 episodes) and
# sac_smc_residual.yml's throughput settings, it lost all 100 validation episodes at every
# checkpoint through 80k steps (20k apart, 285 s of training), where PPO needs 266k-532k steps to
# leave the zero start. With this file's MLP actor, 4 copies, 2 gradient steps per step, gamma
# 0.995, ppo_direct_linear.yml's reward with action-change 100 and SelectBest on 100 episodes, it
# lost 93 to 100 of the 100 validation episodes at every checkpoint through 100k steps (5 min).
# Use: flexjoint train --algo sac --out runs/sac
FlexibleJoint-v0:
  n_envs: 8
  n_timesteps: !!float 4.0e5
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 400000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 40000, episodes: 50, metric: e1_rmse_geomean}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: direct}
        features: {integral: true}
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 10.0, velocity_error: 0.1, effort: 1.0, action_change: 100.0, error_clip: 1.0}
