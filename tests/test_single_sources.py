"""Constants and accessors with one definition, which every user imports."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import flexarm_env  # noqa: F401  (registers the ids)
from agents.envutils import privileged_state
from flexarm_env.dynamics import model
from flexarm_env.fem import link


def test_deformation_kinds_have_one_definition():
    assert model.DEFORMATION_KINDS is link.DEFORMATION_KINDS
    assert sorted(link.DEFORMATION_KINDS) == sorted(set(link.KIND_OF_DOF.values()))


def test_privileged_state_of_the_single_and_the_batched_env():
    env = gym.make("FlexArm2BT-v0")
    env.reset(seed=1)
    states, target = privileged_state(env)
    np.testing.assert_array_equal(states, env.unwrapped.get_state()[None])
    np.testing.assert_array_equal(target, env.unwrapped.target[None])
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=1)
    states, target = privileged_state(venv)
    np.testing.assert_array_equal(states, venv.unwrapped.get_state())
    assert target.shape == (3, 2)
    np.testing.assert_array_equal(target, venv.unwrapped.target)
