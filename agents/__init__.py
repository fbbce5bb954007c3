"""Agents for the FlexArm environments: LQR and PD baselines, SB3 training and evaluation.

Modules (nothing heavy is imported here; each is loaded on use):

- :mod:`agents.lqr` -- the LQR design and policies :class:`~agents.lqr.FullStateLQR`
  (privileged full state) and :class:`~agents.lqr.OutputFeedbackLQR` (steady-state Kalman
  filter on the observations).
- :mod:`agents.linalg` -- matrix checks, ``zoh``, ``dlqr``, ``dlqe`` (scipy's, with the
  Riccati fallbacks).
- :mod:`agents.plant` -- the arm's operating point, output maps and zero-order-hold model.
- :mod:`agents.controller_config` -- ``configs/lqr.yaml``: LQR weights, Kalman noise, PD gains.
- :mod:`agents.baselines` -- zero torque and joint PD.
- :mod:`agents.bound` -- the torque-limited optimum of a ``suppress`` episode (bounded least
  squares on the linearised model): the least RMS tip deflection any controller can reach.
- :mod:`agents.train` -- ``python -m agents.train``: PPO / SAC with Stable-Baselines3.
- :mod:`agents.evaluate` -- ``python -m agents.evaluate``: every policy on the same seeded
  episodes, ``results.json``, ``results.md`` and plots.
- :mod:`agents.throughput` -- ``python -m agents.throughput``: PPO training throughput on the
  batched env against ``DummyVecEnv``.
"""
