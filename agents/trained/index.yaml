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
residual-reach:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_3
  made_by: residual PPO on full-state LQR (python -m agents.train --algo ppo --residual
    lqr --residual-scale 0.3 --seed 2 --timesteps 200000, learning_rate lin_1e-4,
    target_kl 0.02, n_epochs 5, log_std_init -2.5), checkpoint at 100k steps chosen
    on validation seeds 5000-5049 (agents.select_checkpoint); trained on commit 7ea05e8
    dynamics (2026-12-17)
  task: reach
