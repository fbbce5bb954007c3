distilled-reach:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_1
  made_by: DAgger from full-state MPC (python -m agents.distill --task reach --iterations
    8 --arms 32 --seed 50000), 4 stacked normalised observations, 256-256 ReLU; trained
    on the dynamics of commit 119276d (RK8, geometric stiffening; the pinned env rollout
    unchanged since d61a372), 2026-12-25
  task: reach
distilled-suppress:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_2
  made_by: DAgger from full-state MPC (python -m agents.distill --task suppress --iterations
    8 --arms 32 --seed 50000), 4 stacked normalised observations, 256-256 ReLU; trained
    on the dynamics of commit 119276d (RK8, geometric stiffening; the pinned env rollout
    unchanged since d61a372), 2026-12-25
  task: suppress
residual-fade-reach:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_3
  made_by: residual PPO on full-state LQR with a quadratic fade (python -m agents.train
    --algo ppo --residual lqr --residual-scale 1.0 --residual-fade 0.3 --seed 4 --timesteps
    150000, learning_rate lin_1e-4, target_kl 0.02, n_epochs 5, gamma 0.995, log_std_init
    -2.0), checkpoint at 125k steps, the best of five seeds' checkpoints on validation
    seeds 5000-5049 (agents.select_checkpoint); trained on the dynamics of commit
    119276d (RK8, geometric stiffening; the pinned env rollout unchanged since d61a372),
    2026-12-25
  task: reach
residual-reach:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_4
  made_by: 'residual on full-state LQR: DAgger from MPC (python -m agents.distill
    --task reach --residual lqr --iterations 8 --arms 32 --seed 70000), then PPO from
    it (python -m agents.train --algo ppo --residual lqr --init-from DIR --seed 3
    --timesteps 150000, learning_rate lin_3e-5, target_kl 0.01, n_epochs 5, gamma
    0.995), checkpoint at 125k steps, the best of five seeds'' chosen checkpoints
    on validation seeds 5000-5049; 4 stacked normalised observations, 256-256 ReLU;
    trained on the dynamics of commit 119276d (RK8, geometric stiffening; the pinned
    env rollout unchanged since d61a372), 2026-12-25'
  task: reach
residual-suppress:
  algo: ppo
  env_id: FlexArm2BT-v0
  folder: ppo/FlexArm2BT-v0_5
  made_by: DAgger from full-state MPC into a residual on full-state LQR (python -m
    agents.distill --task suppress --residual lqr --iterations 8 --arms 32 --seed
    50000), 4 stacked normalised observations, 256-256 ReLU, one seed; trained on
    the RK8 dynamics of 6c79ce1, 2026-12-18
  task: suppress
sac-reach:
  algo: sac
  env_id: FlexArm2BT-v0
  folder: sac/FlexArm2BT-v0_1
  made_by: SAC from scratch (python -m agents.train --algo sac --env-kwargs task=reach
    --timesteps 50000 --seed 3, configs/sac.yaml untuned), final model; seed 3 was
    the best of three seeds on validation seeds 5000-5049 (agents.seeds) on the RK4
    dynamics, retrained alone; trained on the dynamics of commit 119276d (RK8, geometric
    stiffening; the pinned env rollout unchanged since d61a372), 634 s, 2026-12-25
  task: reach
sac-suppress:
  algo: sac
  env_id: FlexArm2BT-v0
  folder: sac/FlexArm2BT-v0_2
  made_by: SAC from scratch (python -m agents.train --algo sac --env-kwargs task=suppress
    --timesteps 50000 --seed 1, configs/sac.yaml untuned), final model, the best of
    three seeds on validation seeds 5000-5049 (agents.seeds); worse than zero torque;
    trained on the RK8 dynamics of commit 9eb6ff7, 2026-12-18
  task: suppress
tqc-reach:
  algo: tqc
  env_id: FlexArm2BT-v0
  folder: tqc/FlexArm2BT-v0_1
  made_by: TQC from scratch (python -m agents.train --algo tqc --env-kwargs task=reach
    --timesteps 25000 --seed 1, configs/tqc.yaml untuned), final model (25k steps);
    seed 1 was the best of three seeds on validation seeds 5000-5049 (agents.seeds)
    on the RK4 dynamics, retrained alone; trained on the dynamics of commit 119276d
    (RK8, geometric stiffening; the pinned env rollout unchanged since d61a372), 628
    s, 2026-12-25
  task: reach
tqc-suppress:
  algo: tqc
  env_id: FlexArm2BT-v0
  folder: tqc/FlexArm2BT-v0_2
  made_by: TQC from scratch (python -m agents.train --algo tqc --env-kwargs task=suppress
    --timesteps 25000 --seed 1, configs/tqc.yaml untuned), final model, the best of
    three seeds on validation seeds 5000-5049 (agents.seeds); worse than zero torque;
    trained on the RK8 dynamics of commit 9eb6ff7, 2026-12-18
  task: suppress
