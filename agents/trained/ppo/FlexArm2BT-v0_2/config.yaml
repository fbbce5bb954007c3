algo: ppo
env_id: FlexArm2BT-v0
seed: 50000
residual: null
residual_scale: 1.0
residual_fade: null
env_kwargs:
  task: suppress
made_by: agents.distill
