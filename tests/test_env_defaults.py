"""Each environment default has one source, :class:`EnvSettings`: the registered ids, an env
built from the default arm's ``ArmConfig`` and ``EnvSettings()`` agree field by field."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env
from flexarm_env.config import CONFIG_DIR, ArmConfig, read_yaml
from flexarm_env.envs.settings import EnvSettings, load_env_config


def _fields(settings: EnvSettings) -> dict:
    return {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}


@pytest.mark.parametrize("env_id", sorted(flexarm_env.ENV_IDS))
def test_registered_env_and_env_of_its_arm_config_have_the_same_settings(env_id):
    arm, _ = load_env_config(flexarm_env.ENV_IDS[env_id])
    registered = gym.make(env_id)
    from_arm = gym.make(env_id, config=arm)
    a, b = registered.unwrapped, from_arm.unwrapped
    assert isinstance(arm, ArmConfig)
    assert a.core.arm == b.core.arm
    for name, value in _fields(a.settings).items():
        assert getattr(b.settings, name) == value, name
    assert _fields(a.settings) == _fields(EnvSettings())
    np.testing.assert_array_equal(a.core.torque_limits, b.core.torque_limits)
    assert a.core.stepper.substeps == b.core.stepper.substeps
    assert registered.spec.max_episode_steps == a.settings.max_episode_steps
    assert from_arm.spec.max_episode_steps == b.settings.max_episode_steps


def test_shipped_env_configs_leave_every_setting_to_the_defaults():
    for name in flexarm_env.ENV_IDS.values():
        _, settings = load_env_config(name)
        assert settings == EnvSettings(), name


def test_default_torque_limits_are_the_registered_envs():
    """The registered envs drive the arm with 1.25 and 0.3 N m (the sizing rule's 1.2477 and
    0.3067 rounded); ``env: {torque_limits: null}`` asks for the rule itself."""
    env = gym.make("FlexArm2BT-v0")
    np.testing.assert_array_equal(env.unwrapped.core.torque_limits, [1.25, 0.3])
    data = read_yaml(CONFIG_DIR / "flexarm2bt_v0.yaml")
    data["env"] = {"torque_limits": None}
    sized = gym.make("FlexArm2BT-v0", config=data).unwrapped.core.torque_limits
    np.testing.assert_allclose(sized, [1.2477, 0.3067], atol=5e-5)
