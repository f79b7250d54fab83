# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# TD3 commanding the torque directly (ActionMap "direct", a 2 x 128 MLP actor): the recipe of the
# shipped `td3` agent and the default of `flexjoint train --algo td3`. It is the `direct` entry of
# the recipe matrix (tests/test_zoo.py), so there is no separate td3_direct.yml.
# Starting point: the zoo's Pendulum-v1 block (gamma 0.98, buffer_size 2e5, learning_starts
# 1e4, normal action noise 0.1, gradient_steps 1, train_freq 1, learning_rate 1e-3,
# net_arch [400, 300]). Changed for this plant: gamma 0.99 and the reward of the first ppo.yml
# with an action-change weight of 10.
# Throughput for five seeds within 10 min per run: 8 copies of the env, one gradient step per
# vector step (one per 8 env-steps) and [128, 128] networks instead of [400, 300]. The five
# shipped runs, two side by side, ran at 1,020-1,192 env-steps/s, so 6e5 steps took 8.4-9.8 min
# (their manifests; python scripts/learning_curves.py). SelectBest keeps the
# checkpoint, every 4e4 steps, with the fewest failed validation episodes, then the lowest
# median e1_rmse_geomean.
# The single run shipped before (n_envs 1, [400, 300], 1e5 steps, no selection) took 23.7 min at
# 70 env-steps/s. On the selection's 20 validation episodes (seeds 1,000,000-019) it lost 13.
# This file's block with 20 selection episodes, seed 0, lost 10 at 2.4e5 steps and 3 at 6e5
# (8.4 min), at a median e1_rmse_geomean of 0.051 rad (the tuned SMC: 0.0021), the failures
# moving between 3 and 14 from checkpoint to checkpoint, hence 50 selection episodes here.
# Next to try: a 50 N·m torque range (env_kwargs max_torque 50, as sac.yml). With it, seed 0
# lost 3 to 6 of the 50 selection episodes from 2.8e5 steps on (9 to 43 at 100 N·m) and none of
# its 20 manifest episodes (6 at 100 N·m), in 8.5 min; not yet trained over five seeds.
# The rule for the 50 N·m range over five runs (set before they ran): on validation episodes
# not used before, nominal tracking, seeds 1,800,000-199 (200 per run, 1,000 per recipe; flexjoint
# compare --conditions tracking --seeds 1800000:1800200), 50 N·m replaces 100 N·m if it loses
# fewer episodes and its median e1 RMSE over all 1,000, a failed episode counting as the worst,
# is no higher. A failure counts as the worst RMSE, so the rule weighs both at once.
# Tried before, seed 0: with ppo_direct_linear.yml's pure-RL design (a linear zero-start actor,
# its reward with effort 1 and action-change 10, SelectBest on 100 episodes), td3_smc_residual.yml's
# throughput settings and an action noise of 0.15, it lost 84 to 100 of the 100 validation
# episodes at every checkpoint through its 160k steps (6 min).
# Use: flexjoint train --algo td3 --out runs/td3
FlexibleJoint-v0:
  n_envs: 8
  n_timesteps: !!float 6.0e5
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 600000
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
