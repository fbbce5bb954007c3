algo: sac
env_id: FlexArm2BT-v0
seed: 3
vec_env: native
residual: null
residual_scale: 1.0
residual_fade: null
eval_freq: 0
eval_episodes: 8
checkpoint_freq: 12500
save_replay_buffer: true
hyperparams_file: /work/main/configs/sac.yaml
init_from: null
env_kwargs:
  task: reach
n_envs: 4
n_timesteps: 50000
hyperparams:
  batch_size: 256
  buffer_size: 200000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: -1
  learning_rate: 0.00073
  learning_starts: 2000
  n_envs: 4
  n_timesteps: 300000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': False}'
  policy: MlpPolicy
  policy_kwargs: dict(net_arch=[128, 128])
  tau: 0.01
  train_freq: 1
versions:
  python: 3.11.7
  flexarm_env: 0.1.0
  rl_zoo3: 2.9.2
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  gymnasium: 1.4.0
  torch: 2.13.0+cpu
commands:
- python -m agents.train --algo sac --env-kwargs task=reach --timesteps 50000 --seed
  3 --eval-freq 0 --checkpoint-freq 12500 --out runs/retrain/sac-reach-s3 --no-progress
