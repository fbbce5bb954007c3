"""Agents for the FlexArm environments: LQR, MPC and PD baselines, SB3 training and
evaluation.

Modules (nothing heavy is imported here; each is loaded on use):

- :mod:`agents.lqr` -- the LQR design and policies :class:`~agents.lqr.FullStateLQR`
  (privileged full state) and :class:`~agents.lqr.OutputFeedbackLQR` (steady-state Kalman
  filter on the observations).
- :mod:`agents.linalg` -- matrix checks, ``zoh``, ``dlqr``, ``dlqe`` (scipy's, with the
  Riccati fallbacks).
- :mod:`agents.plant` -- the arm's operating point, output maps and zero-order-hold model.
- :mod:`agents.controller_config` -- ``configs/lqr.yaml``: LQR weights, Kalman noise, PD gains.
- :mod:`agents.mpc` -- linear time-varying MPC within the torque limits (OSQP):
  :class:`~agents.mpc.MPCPolicy` (privileged) and :class:`~agents.mpc.OutputFeedbackMPC`
  (on the Kalman estimate), settings in ``configs/mpc.yaml``.
- :mod:`agents.distill` -- ``python -m agents.distill``: a network distilled from MPC by
  DAgger, saved as an SB3 PPO model.
- :mod:`agents.residual` -- residual RL on LQR: env wrappers adding a learned action to LQR's.
- :mod:`agents.baselines` -- zero torque and joint PD.
- :mod:`agents.bound` -- the torque-limited optimum of a ``suppress`` episode (bounded least
  squares on the linearised model): the least RMS tip deflection any controller can reach.
- :mod:`agents.train` -- ``python -m agents.train``: training on rl_zoo3's
  ``ExperimentManager`` (PPO, SAC, TQC, ...) on the natively batched env.
- :mod:`agents.evaluate` -- ``python -m agents.evaluate``: every policy on the same seeded
  episodes, ``results.json``; :mod:`agents.report` writes ``results.md`` and the plots.
- :mod:`agents.throughput` -- ``python -m agents.throughput``: PPO training throughput on the
  batched env against ``DummyVecEnv``.
"""
