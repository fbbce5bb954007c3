# SAC hyperparameters (agents/train.py), keyed by env id as in rl-baselines3-zoo.
# Run keys as in ppo.yaml; every other key is a keyword of stable_baselines3.SAC.
# Sized for a 2-core CPU: 4 envs on the batched env, one gradient step per 4 transitions,
# a 200k replay buffer (about 45 MB when saved for --resume).
FlexArm2BT-v0: &sac
  n_envs: 4
  n_timesteps: 3.0e+5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs: {}
  eval_freq: 20000
  eval_episodes: 8
  checkpoint_freq: 50000
  save_replay_buffer: true
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: 7.3e-4
  gamma: 0.99
  tau: 0.01
  ent_coef: auto
  policy_kwargs:
    net_arch: [128, 128]
FlexArm2B-v0: *sac
