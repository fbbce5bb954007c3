"""The Gymnasium environments (imports nothing heavy; import the modules you need).

- :mod:`flexarm_env.envs.flexarm`: :class:`~flexarm_env.envs.flexarm.FlexArm2BTEnv`, the single
  environment behind ``FlexArm2BT-v0`` and ``FlexArm2B-v0``.
- :mod:`flexarm_env.envs.vector`: :class:`~flexarm_env.envs.vector.FlexArm2BTVectorEnv`, the
  natively batched Gymnasium ``VectorEnv``.
- :mod:`flexarm_env.envs.sb3`: :class:`~flexarm_env.envs.sb3.FlexArmSB3VecEnv`, the
  Stable-Baselines3 ``VecEnv`` adapter (needs stable-baselines3).
- :mod:`flexarm_env.envs.core`: the array logic both environments share (tasks, observation,
  reward, termination, info).
- :mod:`flexarm_env.envs.physics`: the model, stepper and quasi-static shape built once per arm
  and shared, the torque sizing and the substep rule.
- :mod:`flexarm_env.envs.settings`: :class:`~flexarm_env.envs.settings.EnvSettings` and the
  configuration loading.
- :mod:`flexarm_env.envs.render`: drawing (matplotlib, imported lazily by ``render``).
"""
