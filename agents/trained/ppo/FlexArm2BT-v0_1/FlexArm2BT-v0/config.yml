frame_stack: 4
normalize: '{''norm_obs'': True, ''norm_reward'': False}'
