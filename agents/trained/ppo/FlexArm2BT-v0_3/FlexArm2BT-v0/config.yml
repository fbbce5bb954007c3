batch_size: 256
clip_range: 0.2
ent_coef: 0.0
env_wrapper:
- agents.residual.ResidualLQR:
    fade: 0.3
    scale: 1.0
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
