algo: ppo
env_id: FlexArm2BT-v0
seed: 3
vec_env: native
residual: lqr
residual_scale: 1.0
residual_fade: null
eval_freq: 0
eval_episodes: 8
checkpoint_freq: 25000
save_replay_buffer: true
hyperparams_file: /work/main/configs/ppo.yaml
init_from: /work/main/runs/retrain/distill_res_reach_70000
env_kwargs:
  task: reach
n_envs: 8
n_timesteps: 150000
hyperparams:
  batch_size: 256
  clip_range: 0.2
  ent_coef: 0.0
  frame_stack: 4
  gae_lambda: 0.95
  gamma: 0.995
  learning_rate: lin_3e-5
  max_grad_norm: 0.5
  n_envs: 8
  n_epochs: 5
  n_steps: 256
  n_timesteps: 1000000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  policy: MlpPolicy
  policy_kwargs: dict(log_std_init=-0.5, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
    64], vf=[64, 64]))
  target_kl: 0.01
versions:
  python: 3.11.7
  flexarm_env: 0.1.0
  rl_zoo3: 2.9.2
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  gymnasium: 1.4.0
  torch: 2.13.0+cpu
commands:
- python -m agents.train --algo ppo --residual lqr --init-from runs/retrain/distill_res_reach_70000
  --env-kwargs task=reach --timesteps 150000 --seed 3 --eval-freq 0 --checkpoint-freq
  25000 --hyperparams learning_rate=lin_3e-5 target_kl=0.01 n_epochs=5 gamma=0.995
  --out runs/retrain/ftres-70000 --no-progress
