algo: ppo
env_id: FlexArm2BT-v0
seed: 50000
residual: lqr
residual_scale: 1.0
residual_fade: null
env_kwargs:
  task: suppress
made_by: agents.distill
