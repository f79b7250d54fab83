# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# SAC commanding the torque directly (ActionMap "direct"): the same block as sac.yml, which
# trained the shipped SAC agent and keeps its name because that agent's manifest names it.
# sac.yml's comments give its starting point (the zoo's Pendulum-v1 block) and what was changed.
# With ppo_direct_linear.yml's pure-RL design instead (a linear zero-start actor, its reward
# with effort 1 and action-change 10, SelectBest on 100 episodes) and sac_smc_residual.yml's
# throughput settings, seed 0 lost all 100 validation episodes at every checkpoint through 80k
# steps (20k apart, 285 s of training), where PPO needs 266k-532k steps to leave the zero start.
# With this file's MLP actor instead, 4 copies, 2 gradient steps per step, gamma 0.995,
# ppo_direct_linear.yml's reward with action-change 100 and SelectBest on 100 episodes, seed 0
# lost 93 to 100 of the 100 validation episodes at every checkpoint through 100k steps (20k
# apart, about 5 min).
# Use: flexjoint train --algo sac --hyperparams baselines/hyperparams/sac_direct.yml --out runs/sac-direct
FlexibleJoint-v0:
  n_envs: 1
  n_timesteps: !!float 3.0e5
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: direct}
        features: {integral: true}
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 10.0, velocity_error: 0.1, effort: 1.0, action_change: 100.0, error_clip: 1.0}
