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
