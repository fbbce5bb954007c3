batch_size: 256
clip_range: 0.2
ent_coef: 0.0
env_wrapper:
- agents.residual.ResidualLQR:
    scale: 1.0
frame_stack: 4
gae_lambda: 0.95
gamma: 0.995
learning_rate: lin_3e-5
max_grad_norm: 0.5
n_envs: 8
n_epochs: 5
n_steps: 256
n_timesteps: 1000000.0
normalize: '{''norm_obs'': True, ''norm_reward'': False}'
policy: MlpPolicy
target_kl: 0.01
