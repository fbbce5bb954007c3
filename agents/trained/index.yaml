distilled-reach:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_1
  made_by: DAgger from full-state MPC (python -m agents.distill --task reach --iterations
    8 --arms 32 --seed 50000), 4 stacked normalised observations, 256-256 ReLU; 2026-12-17
    dynamics
  task: reach
distilled-suppress:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_2
  made_by: DAgger from full-state MPC (python -m agents.distill --task suppress --iterations
    8 --arms 32 --seed 50000), 4 stacked normalised observations, 256-256 ReLU; 2026-12-17
    dynamics
  task: suppress
