# PPO hyperparameters (agents/train.py), keyed by env id as in rl-baselines3-zoo.
# Run keys: n_envs, n_timesteps, policy, normalize (VecNormalize options or true/false),
# env_kwargs, eval_freq / checkpoint_freq (timesteps, 0: off), eval_episodes. Every other key
# is a keyword of stable_baselines3.PPO; "lin_<x>" is a linear schedule from x to 0.
# Starting point: the zoo's settings for small continuous-control tasks (Pendulum, Reacher),
# with 8 envs on the batched env and 2048-step rollouts.
FlexArm2BT-v0: &ppo
  n_envs: 8
  n_timesteps: 1.0e+6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {}
  eval_freq: 20000
  eval_episodes: 8
  checkpoint_freq: 50000
  n_steps: 256           # per env: 2048 transitions a rollout
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -0.5
FlexArm2B-v0: *ppo
