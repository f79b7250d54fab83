# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO on FlexibleJoint-v0 commanding the torque directly (ActionMap "direct"): the block the
# teaching examples and exercises start from (examples/04_train_ppo.py, exercises/solutions/),
# whose results docs/rl_on_this_plant.md and docs/exercises.md report. The shipped agent is
# trained with ppo.yml, which commands a correction to the model's feedforward instead.
# Starting point: the zoo's Pendulum-v1 block (n_steps 1024, gae_lambda 0.95, gamma 0.9,
# n_epochs 10, ent_coef 0.0, learning_rate 1e-3, clip_range 0.2, use_sde True,
# sde_sample_freq 4, normalize true). Changed for this plant: a 10 ms step makes a horizon
# of a second 100 steps, so gamma 0.99; observations are already scaled features
# (baselines/rl/features.py), so no observation normalization, only the reward's; the gSDE
# policy squashes its output with tanh, as SAC does, so that the mean cannot sit beyond the
# torque limit (unsquashed, PPO learned to bang between the limits).
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_direct.yml --out runs/ppo-direct
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 3.0e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 512
  gae_lambda: 0.95
  gamma: 0.99
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: 3.0e-4
  clip_range: 0.2
  use_sde: true
  sde_sample_freq: 4
  normalize: {norm_obs: false, norm_reward: true}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: direct}
        features: {integral: true}
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -2.0
    squash_output: true
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 10.0, velocity_error: 0.1, effort: 1.0, action_change: 10.0, error_clip: 1.0}
