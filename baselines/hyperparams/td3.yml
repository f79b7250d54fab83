# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# TD3 commanding the torque directly (ActionMap "direct", a 2 x 128 MLP actor) in a 50 N·m range
# (env_kwargs max_torque 50: a full action is 50 N·m): the recipe of the shipped `td3` agent and
# the default of `flexjoint train --algo td3`. It is the `direct` entry of the recipe matrix
# (tests/test_zoo.py), so there is no separate td3_direct.yml.
# Starting point: the zoo's Pendulum-v1 block (gamma 0.98, buffer_size 2e5, learning_starts
# 1e4, normal action noise 0.1, gradient_steps 1, train_freq 1, learning_rate 1e-3,
# net_arch [400, 300]). Changed for this plant: gamma 0.99 and the reward of the first ppo.yml
# with an action-change weight of 10.
# Throughput for five seeds within 10 min per run: 8 copies of the env, one gradient step per
# vector step (one per 8 env-steps) and [128, 128] networks instead of [400, 300]. SelectBest
# keeps the checkpoint, every 4e4 steps, with the fewest failed validation episodes, then the
# lowest median e1_rmse_geomean. 4e5 steps: the five 50 N·m runs below ran 6e5 steps, two side
# by side, in 9.0-11.3 min (the machine slowing as they went), and SelectBest kept checkpoints at
# 2.0e5-3.2e5 steps. A run is the same to the bit over its first steps whatever its length (a
# constant learning rate and action noise, a buffer that never fills), so 4e5 steps keep the same
# five checkpoints, the same policy.npz to the hash, at two thirds of the time. The five shipped
# runs (flexjoint sweep --algos td3 --seeds 0:5 --cpus 2: two side by side, the fifth alone) ran
# at 862-1,020 env-steps/s, 6.5-7.7 min each (their manifests; python scripts/learning_curves.py),
# and their policy.npz are those of the 6e5-step runs, hash for hash.
# The single run shipped before (n_envs 1, [400, 300], 1e5 steps, no selection) took 23.7 min at
# 70 env-steps/s. On the selection's 20 validation episodes (seeds 1,000,000-019) it lost 13.
# This file's block at 100 N·m with 20 selection episodes, seed 0, lost 10 at 2.4e5 steps and 3
# at 6e5 (8.4 min), at a median e1_rmse_geomean of 0.051 rad (the tuned SMC: 0.0021), the
# failures moving between 3 and 14 from checkpoint to checkpoint, hence 50 selection episodes.
# The torque range: five runs at 100 N·m (the shipped td3 before this one) lost 36, 19, 1, 17 and
# 34 of 100 benchmark episodes, 55 of the 107 by divergence. At 50 N·m seed 0 lost 3 to 6 of the
# 50 selection episodes from 2.8e5 steps on (9 to 43 at 100 N·m). The rule, set before the five
# 50 N·m runs (flexjoint sweep --algos td3 --hyperparams FILE --seeds 0:5 --cpus 2): on validation
# episodes not used before, nominal tracking, seeds 1,800,000-199 (200 per run, 1,000 per recipe;
# flexjoint compare --conditions tracking --seeds 1800000:1800200), 50 N·m replaces 100 N·m if it
# loses fewer episodes and its median e1 RMSE over all 1,000, a failed episode counting as the
# worst, is no higher. 50 N·m lost 31 against 155 (per run 10, 12, 5, 0, 4 against 52, 24, 2, 17,
# 60; 7 diverged against 87), at a median of 0.0473 rad against 0.0557: taken. Over the episodes
# that did not fail: IQM RMSE 0.0467 against 0.0507, steady RMSE 0.0221 against 0.0391, RMS torque
# 9.93 against 15.4 N·m, TV(u)/s 230 against 720 N·m/s. On the sweep's own 30 validation episodes
# per run (seeds 1,700,000-029): 5 of 150 failed against 29. The same rule kept sac.yml at 100 N·m.
# Tried before, seed 0: with ppo_direct_linear.yml's pure-RL design (a linear zero-start actor,
# its reward with effort 1 and action-change 10, SelectBest on 100 episodes), td3_smc_residual.yml's
# throughput settings and an action noise of 0.15, it lost 84 to 100 of the 100 validation
# episodes at every checkpoint through its 160k steps (6 min).
# Use: flexjoint train --algo td3 --out runs/td3
FlexibleJoint-v0:
  n_envs: 8
  n_timesteps: !!float 4.0e5
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 400000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  callback:
    - baselines.rl.callbacks.SelectBest: {every: 40000, episodes: 50, metric: e1_rmse_geomean}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: direct}
        features: {integral: true}
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 10.0, velocity_error: 0.1, effort: 1.0, action_change: 10.0, error_clip: 1.0}
    max_torque: 50.0
