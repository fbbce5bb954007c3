"""flexarm_env: a two-link flexible manipulator with bending and torsion as a Gymnasium benchmark.

Layers go one way: :mod:`flexarm_env.fem` -> :mod:`flexarm_env.dynamics` ->
:mod:`flexarm_env.envs`; agents live in the top-level ``agents`` package.
"""

__version__ = "0.1.0"
