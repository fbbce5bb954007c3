# TQC (sb3-contrib) hyperparameters in rl-baselines3-zoo's format, keyed by env id (keys as in
# ppo.yaml; every other key is a keyword of sb3_contrib.TQC): python -m rl_zoo3.train --algo tqc
# --env FlexArm2BT-v0 --gym-packages flexarm_env -conf configs/tqc.yaml, or
# python -m agents.train --algo tqc. SAC's settings (sac.yaml, one update per transition) with
# TQC's distributional critics: 2 critics of 25 quantiles, the top 2 of each dropped.
# Starting point (not tuned; Optuna studies at 30k steps a trial, 14 trials on reach and 9 on
# suppress, found nothing better: docs/tuning.md).
FlexArm2BT-v0: &tqc
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: -1
  learning_rate: !!float 7.3e-4
  gamma: 0.99
  tau: 0.01
  ent_coef: 'auto'
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[128, 128], n_critics=2, n_quantiles=25)"
FlexArm2B-v0: *tqc
