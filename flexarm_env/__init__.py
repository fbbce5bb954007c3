"""flexarm_env: a two-link flexible manipulator with bending and torsion as a Gymnasium benchmark.

Layers go one way: :mod:`flexarm_env.fem` -> :mod:`flexarm_env.dynamics` ->
:mod:`flexarm_env.envs`; agents live in the top-level ``agents`` package.

Importing the package registers the Gymnasium ids (Gymnasium 1.x has no plugin auto-loading, so
``gymnasium.make("FlexArm2BT-v0")`` needs ``import flexarm_env`` first;
``gymnasium.make("flexarm_env:FlexArm2BT-v0")`` imports it itself):

- ``FlexArm2BT-v0``: bending and torsion (space-frame element), ``configs/flexarm2bt_v0.yaml``.
- ``FlexArm2B-v0``: the same arm, bending only (plane-frame element),
  ``configs/flexarm2b_v0.yaml``.

Both have a TimeLimit of :data:`MAX_EPISODE_STEPS` (the settings' default) and a
``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=N, vectorization_mode=
"vector_entry_point")`` gives the natively batched
:class:`~flexarm_env.envs.vector.FlexArm2BTVectorEnv`.
"""

from flexarm_env.envs.settings import EnvSettings as _EnvSettings

__version__ = "0.1.0"

#: The registered ids and their shipped configurations.
ENV_IDS = {"FlexArm2BT-v0": "flexarm2bt_v0", "FlexArm2B-v0": "flexarm2b_v0"}

#: Episode length of the registered ids (their TimeLimit): the ``EnvSettings`` default, which
#: the shipped configs leave unset.
MAX_EPISODE_STEPS = _EnvSettings.max_episode_steps


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, config in ENV_IDS.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="flexarm_env.envs.flexarm:FlexArm2BTEnv",
            vector_entry_point="flexarm_env.envs.vector:FlexArm2BTVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"config": config},
        )


_register()
