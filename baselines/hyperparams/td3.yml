# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# TD3 on FlexibleJoint-v0, in the style of rl-baselines3-zoo's hyperparams/td3.yml.
# Starting point: the zoo's Pendulum-v1 block (gamma 0.98, buffer_size 2e5, learning_starts
# 1e4, normal action noise 0.1, gradient_steps 1, train_freq 1, learning_rate 1e-3,
# net_arch [400, 300]). Changed for this plant: gamma 0.99 and the reward of ppo.yml.
FlexibleJoint-v0:
  n_envs: 1
  n_timesteps: !!float 3.0e5
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: direct}
        features: {integral: true}
  policy_kwargs:
    net_arch: [400, 300]
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 10.0, velocity_error: 0.1, effort: 1.0, action_change: 10.0, error_clip: 1.0}
