algo: ppo
env_id: FlexArm2BT-v0
seed: 4
vec_env: native
residual: lqr
residual_scale: 1.0
residual_fade: 0.3
eval_freq: 0
eval_episodes: 8
checkpoint_freq: 25000
save_replay_buffer: true
hyperparams_file: /work/main/configs/ppo.yaml
init_from: null
env_kwargs:
  task: reach
n_envs: 8
n_timesteps: 150000
hyperparams:
  batch_size: 256
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.995
  learning_rate: lin_1e-4
  max_grad_norm: 0.5
  n_envs: 8
  n_epochs: 5
  n_steps: 256
  n_timesteps: 1000000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  policy: MlpPolicy
  policy_kwargs: dict(log_std_init=-2.0, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
    64], vf=[64, 64]))
  target_kl: 0.02
versions:
  python: 3.11.7
  flexarm_env: 0.1.0
  rl_zoo3: 2.9.2
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  gymnasium: 1.4.0
  torch: 2.13.0+cpu
commands:
- python -m agents.train --algo ppo --residual lqr --residual-scale 1.0 --residual-fade
  0.3 --env-kwargs task=reach --seed 4 --timesteps 150000 --eval-freq 0 --checkpoint-freq
  25000 --hyperparams learning_rate=lin_1e-4 target_kl=0.02 n_epochs=5 gamma=0.995
  'policy_kwargs=dict(log_std_init=-2.0, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
  64], vf=[64, 64]))' --out runs/retrain/fade-4 --no-progress
