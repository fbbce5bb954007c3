env_wrapper:
- agents.residual.ResidualLQR:
    scale: 1.0
frame_stack: 4
normalize: '{''norm_obs'': True, ''norm_reward'': False}'
