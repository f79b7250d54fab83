# An rl-zoo3 hyperparameter file (baselines/rl/hyperparams.py explains the keys), run by either of
#   flexjoint train --algo ALGO --hyperparams FILE --out runs/NAME
#   python -m rl_zoo3.train --algo ALGO --env FlexibleJoint-v0 --gym-packages flexjoint_gym -conf FILE
# Pure RL: PPO commanding the torque itself (ActionMap "direct", no model inside the action),
# with a linear actor. The benchmark's row of what RL does without the SMC or the feedforward.
# Starting point: ppo_direct.yml (the teaching block, an MLP actor). Changed:
# - a linear actor (`pi: []`) that starts at zero (ZeroActorPolicy: zero torque at step 0) and
#   an exploration std of e^-2 (13.5 N·m);
# - the reward of ppo_smc_residual.yml (with its logarithmic error term) plus the env's
#   effort (1) and action-change (10) terms, which under `direct` see only the agent's torque;
# - gamma 0.995, a linearly decaying learning rate and SelectBest on e1_rmse_geomean;
# - 1.5e6 steps. One validation run (seed 0, selection on whole-episode RMSE, no
#   logarithmic term) reached 0.92x LQR's whole-episode RMSE with 4 of 40 episodes lost.
# - SelectBest on 100 episodes, not 20: a checkpoint with a lower RMSE often loses track on a
#   few of the most demanding references (the torque saturates and the integral winds up), a
#   rate 20 episodes do not see.
# The exploration std: at e^-3, one of five runs never left its zero-torque start (every
# checkpoint failed every validation episode through 1.5e6 steps) and another lost 11 of 1000
# validation episodes (seeds 1,700,000-999) with the checkpoint its 20-episode selection kept.
# At e^-2 with 100 selection episodes the same two seeds (2 and 0) left the start after 266k and
# 532k steps and lost 0 and 7 of those 1000 episodes. A heavier action-change weight (30) with
# e^-2 had not left the start after 745k steps. This file's five runs (a sweep of seeds 0-4), 200
# validation episodes each: 2 of 1000 lost (the e^-3 runs: 197), and IQM paired ratios to the
# tuned SMC of RMSE 0.44, steady RMSE 43, RMS torque 1.76 and TV(u)/s 5.05 (e^-3: 0.46, 77,
# 1.31, 2.27); the worst run's median steady RMSE is 1.8x the recipe's median (e^-3: 11.8x).
# Then SelectBest on 300 episodes, and within 2.5x the tuned SMC's median TV(u)/s on them when a
# checkpoint with as few failures is (`limits`). The same training as the runs above (seeds 0-4);
# on 1000 validation episodes each (flexjoint compare --policies smc-tuned lqr ppo-direct-linear
# --conditions tracking --seeds 1700000:1701000) these five lose 0 of 5000 (100 selection
# episodes: 10 of 5000), at IQM paired ratios to the tuned SMC of RMSE 0.46, steady RMSE 47,
# RMS torque 1.68 and TV(u)/s 5.1 (100 episodes: 0.45, 43, 1.70, 4.9). Only seed 3 has a
# checkpoint within the bound among its safest: the TV of this design is the seed's, not the
# selection's. Tried against it, on validation: the bound at 3x with 100 episodes kept the same
# five checkpoints; an effort weight of 10 (seeds 0-3) left seed 0 at its zero-torque start
# through 1.5e6 steps; a low-passed torque (smoothing 0.5, seed 1) had no checkpoint within 3x.
# An exploration std of e^-2.5 with this selection (seeds 0-4, 5.5-6.5 min each): 0 of 5000 lost,
# RMSE 0.44, steady RMSE 51, RMS torque 1.42, TV(u)/s 3.09 (four of five runs within the bound),
# but the worst run's median steady RMSE is 2.2x the recipe's median (e^-2: 1.8x). Not taken.
# Then a 50 N·m torque range (env_kwargs max_torque 50): a full action is 50 N·m,
# half the benchmark's limit, which the agent keeps in any env (AgentPolicy scales its actions
# to the env's limit). The runs above sit at ±100 N·m through most transients, and that bang is
# their TV. The effort and action-change weights are quartered (0.25 and 2.5) so that their
# penalties per N·m are the ones above; the selection is unchanged. Five runs (flexjoint sweep
# --seeds 0:5 --cpus 2), 5.4-5.8 min each at 4,350-4,680 env-steps/s. On the 200 validation
# episodes per run above, IQM of paired ratios to the tuned SMC (the ±100 N·m runs in brackets):
# 0 of 1000 lost (0), RMSE 0.471 (0.454), steady RMSE 36.3 (47.4), RMS torque 1.33 (1.74),
# TV(u)/s 2.79 [2.41, 3.22] (5.22); the worst run's median steady RMSE is 2.75x the recipe's
# median (1.79x), and under mismatch-40% two runs lost 20 of 400 episodes (38 of 400). Selecting
# on the steady RMSE (e1_rmse_after) instead kept the same checkpoints in seeds 0 and 1, whose
# run 1 is the one far from the median: its only checkpoint within the TV bound and without
# failures is at 586k steps.
# Then the TV bound at the target, 3x (this file): the same training; only run 1 keeps another
# checkpoint (1,278k steps), the others keep theirs bit for bit. 5.8-6.2 min per run at
# 4,033-4,321 env-steps/s. On the same 200 validation episodes per run: 0 of 1000 lost, RMSE
# 0.466, steady RMSE 34.1, RMS torque 1.35, TV(u)/s 2.95 [2.49, 3.5]; the worst run's median
# steady RMSE is 1.34x the recipe's median (run 1: 0.00333 rad, was 0.00817).
# A 40 N·m range (the weights scaled the same way; seeds 0 and 1 finished): every checkpoint of
# both failed some of the 300 selection episodes (the kept ones 1 and 2), where the 50 N·m runs
# keep checkpoints with none. Not taken.
# Use: flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo_direct_linear.yml --out runs/ppo-direct-linear
FlexibleJoint-v0:
  n_envs: 16
  n_timesteps: !!float 1.5e6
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
    - baselines.rl.callbacks.SelectBest: {every: 50000, episodes: 300, metric: e1_rmse_geomean, limits: {torque_tv_rate: 3.0}}
  env_wrapper:
    - baselines.rl.wrappers.FeatureWrapper:
        action: {design: direct}
        features: {integral: true}
  env_kwargs:
    max_torque: 50.0
    reward_weights: {error: 100.0, abs_error: 100.0, log_error: 2.0, log_error_scale: 5.0e-5, velocity_error: 10.0, effort: 0.25, action_change: 2.5, error_clip: 1.0}
