# SAC hyperparameters in rl-baselines3-zoo's format, keyed by env id (keys as in ppo.yaml;
# every other key is a keyword of SAC): python -m rl_zoo3.train --algo sac --env FlexArm2BT-v0
# --gym-packages flexarm_env -conf configs/sac.yaml, or python -m agents.train --algo sac.
# Replay ratio: train_freq 1 (one step of every env) and gradient_steps -1 (as many gradient
# steps as transitions collected) make one update per transition at any n_envs, the ratio of
# the SAC paper, until a tuning study picks another. A 200k buffer is about 45 MB when saved.
# Starting point: zoo's settings for small continuous-control tasks. Not tuned: Optuna studies
# on reach and suppress at 30k steps a trial found nothing better (docs/tuning.md).
FlexArm2BT-v0: &sac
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
  policy_kwargs: "dict(net_arch=[128, 128])"
FlexArm2B-v0: *sac
