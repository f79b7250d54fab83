# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# PPO commanding a correction to the tuned SMC's torque (ActionMap "smc-residual":
# u = u_smc + 20 N·m · a, u_smc the law of SlidingModeController with TUNED_10MS_GAINS on the
# nominal model): residual policy learning on top of the paper's controller.
# Starting point: ppo.yml (the shipped PPO's block, itself from the zoo's Pendulum-v1 block; its
# comments say what was changed for this plant). Changed:
# - the action design smc-residual instead of feedforward (same 20 N·m, linear, change_weight 1);
# - policy ZeroActorPolicy (baselines/rl/policies.py): the linear actor's weights and bias start
#   at zero, so that the first policy is exactly the tuned SMC (tests/test_actions.py,
#   tests/test_inference.py check it bit for bit);
# - 1.2e6 steps instead of 2.4e6 (the probe of issue 14 trained this recipe for 0.6 and 1.2 M steps).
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 20, metric: e1_rmse_after}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: smc-residual, residual_torque: 20.0, expo: 0.0, smoothing: 0.0, change_weight: 1.0}
        features: {integral: true}
  env_kwargs:
    reward_weights: {error: 100.0, abs_error: 100.0, velocity_error: 10.0, effort: 0.0, action_change: 0.0, error_clip: 1.0}
