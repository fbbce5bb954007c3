# PPO hyperparameters in rl-baselines3-zoo's format, keyed by env id: load with
#   python -m rl_zoo3.train --algo ppo --env FlexArm2BT-v0 --gym-packages flexarm_env \
#       -conf configs/ppo.yaml
# or through python -m agents.train --algo ppo (the natively batched env).
# Zoo's keys: n_envs, n_timesteps, policy, normalize (true, or a Python dict string of
# VecNormalize options), policy_kwargs (a Python expression string, nn is torch.nn);
# "lin_<x>" is a linear schedule from x to 0; every other key is a keyword of PPO.
# Evaluation and checkpoint frequencies are command-line flags, not hyperparameters.
# Starting point (not tuned: no Optuna study of docs/tuning.md gave a setting that was
# adopted): zoo's settings for small continuous-control tasks (Pendulum,
# Reacher), 8 envs and 2048-transition rollouts.
FlexArm2BT-v0: &ppo
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-0.5, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexArm2B-v0: *ppo
